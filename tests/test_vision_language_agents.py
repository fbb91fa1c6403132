"""CLIP, BLIP VQA and BLIP-2 agents on tiny randomly initialised models built from transformers
configs (no weights for them exist in any registry package reachable here): the real code path,
shapes, label order, batching, fine-tuning and the errors for missing weights."""

import numpy as np
import pytest

from agents import language, make_agent
from agents.models import ModelNotAvailableError
from roomenv import labels

pytestmark = pytest.mark.slow
ROOMS = labels.ROOM_LABELS
VOCAB = labels.vocabulary("nyuClass")
KITCHEN = ROOMS.index("kitchen")


def views(n=3, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        hot = np.zeros(len(VOCAB), np.int8)
        hot[[VOCAB.index("stove"), VOCAB.index("sink")]] = 1
        out.append({"rgb": rng.integers(0, 255, (40, 48, 3), dtype=np.uint8), "objects": hot})
    return out


def test_clip_scores_are_the_models_image_text_logits_in_label_order(tiny_clip):
    import torch

    agent = make_agent("clip", ROOMS, VOCAB, "nyuClass", model=tiny_clip)
    batch = views()
    scores = agent.batch_scores(batch)
    assert scores.shape == (3, len(ROOMS)) and np.allclose(np.exp(scores).sum(axis=1), 1)
    np.testing.assert_allclose(np.stack([agent.scores(v) for v in batch]), scores, atol=1e-5)   # batching
    tokenizer, processor, model = agent.model()
    prompts = [f"a photo of {language.article(r)}." for r in ROOMS]
    assert [agent.prompt_texts(r)[0] for r in ROOMS] == prompts
    inputs = tokenizer(prompts, padding="max_length", max_length=64, return_tensors="pt")
    pixels = processor(images=[batch[0]["rgb"]], return_tensors="pt")["pixel_values"]
    with torch.no_grad():
        logits = model(input_ids=inputs["input_ids"], attention_mask=inputs["attention_mask"],
                       pixel_values=pixels).logits_per_image[0]
    np.testing.assert_allclose(scores[0], torch.log_softmax(logits, -1).numpy(), atol=1e-4)


def test_clip_prompt_ensemble_and_bad_prompts(tiny_clip):
    agent = make_agent("clip", ROOMS, VOCAB, "nyuClass", model=tiny_clip,
                       prompts=["a photo of {article}.", "the inside of {article}, a room in a house."])
    assert agent.prompt_texts("office") == ["a photo of an office.", "the inside of an office, a room in a house."]
    assert agent.batch_scores(views(2)).shape == (2, len(ROOMS))
    with pytest.raises(ValueError, match="prompts must be strings with"):
        make_agent("clip", ROOMS, VOCAB, "nyuClass", model=tiny_clip, prompts=["a photo"])


def brute_force_answer_logprob(agent, obs, label):
    """log P(label | view, question) for one view and one label, straight through BLIP's parts."""
    import torch

    tokenizer, processor, model = agent.model()
    pixels = processor(images=[obs["rgb"]], return_tensors="pt")["pixel_values"]
    question = tokenizer([agent.prompt(obs)], return_tensors="pt")
    answer = tokenizer([label], return_tensors="pt")["input_ids"]
    answer[:, 0] = model.decoder_start_token_id
    with torch.no_grad():
        image = model.vision_model(pixel_values=pixels).last_hidden_state
        states = model.text_encoder(input_ids=question["input_ids"], attention_mask=question["attention_mask"],
                                    encoder_hidden_states=image)[0]
        logits = model.text_decoder(input_ids=answer, encoder_hidden_states=states).logits
    logp = torch.log_softmax(logits[0, :-1].float(), -1)
    return float(logp.gather(-1, answer[0, 1:, None]).sum())


def test_blip_vqa_scores_each_label_as_the_answer(tiny_blip):
    agent = make_agent("blip-vqa", ROOMS, VOCAB, "nyuClass", model=tiny_blip)
    assert not agent.trainable       # zero-shot by default
    batch = views()
    scores = agent.batch_scores(batch)
    assert scores.shape == (3, len(ROOMS))
    np.testing.assert_allclose(np.stack([agent.scores(v) for v in batch]), scores, atol=1e-4)
    raw = np.array([brute_force_answer_logprob(agent, batch[0], r) for r in ROOMS])
    np.testing.assert_allclose(scores[0], raw - np.log(np.exp(raw).sum()), atol=1e-3)
    with_objects = make_agent("blip-vqa", ROOMS, VOCAB, "nyuClass", model=tiny_blip, objects=True)
    assert with_objects.prompt(batch[0]) == "This room contains a sink and a stove. What type of room is this?"
    assert set(with_objects.needs) == {"rgb", "objects"}


def test_blip_vqa_fine_tuning_moves_towards_the_training_label(tiny_blip, tmp_path):
    agent = make_agent("blip-vqa", ROOMS, VOCAB, "nyuClass", model=tiny_blip, epochs=3, lr=1e-3, batch_size=2,
                       progress=False)
    assert agent.trainable
    batch = views(4)
    before = agent.batch_scores(batch)[:, KITCHEN].mean()
    agent.fit([(v, KITCHEN) for v in batch])
    after = agent.batch_scores(batch)
    assert after[:, KITCHEN].mean() > before + 0.5
    agent.save(tmp_path / "blip.pkl")
    again = type(agent).load(tmp_path / "blip.pkl")
    np.testing.assert_allclose(again.batch_scores(batch), after, atol=1e-4)   # the tuned weights are kept


def test_blip2_caption_scores_each_caption(tiny_blip2):
    import torch

    agent = make_agent("blip2-caption", ROOMS, VOCAB, "nyuClass", model=tiny_blip2)
    batch = views(2)
    scores = agent.batch_scores(batch)
    assert scores.shape == (2, len(ROOMS)) and np.all(np.isfinite(scores))
    np.testing.assert_allclose(agent.scores(batch[1]), scores[1], atol=1e-4)
    # brute force for one label: the whole sequence through the language model, no padding
    tokenizer, processor, model = agent.model()
    pixels = processor(images=[batch[0]["rgb"]], return_tensors="pt")["pixel_values"]
    prefix = tokenizer("This room is")["input_ids"]
    raw = []
    for room in ROOMS:
        answer = tokenizer(" " + language.article(room) + ".", add_special_tokens=False)["input_ids"]
        ids = torch.tensor([prefix + answer])
        with torch.no_grad():
            queries = model.get_image_features(pixel_values=pixels, return_dict=True).pooler_output
            embeds = torch.cat([queries, model.get_input_embeddings()(ids)], dim=1)
            logp = torch.log_softmax(model.language_model(inputs_embeds=embeds).logits[0].float(), -1)
        q = queries.shape[1]
        raw.append(sum(float(logp[q + len(prefix) + i - 1, t]) for i, t in enumerate(answer)))
    raw = np.array(raw)
    np.testing.assert_allclose(scores[0], raw - np.log(np.exp(raw).sum()), atol=1e-3)


@pytest.mark.parametrize("name", ["clip", "blip-vqa", "blip2-caption"])
def test_vision_language_agents_need_weights(name, tmp_path):
    with pytest.raises(ModelNotAvailableError, match=f"{name} needs weights: .*pass a local directory or hub id"):
        make_agent(name, ROOMS, VOCAB, "nyuClass").scores(views(1)[0])
    with pytest.raises(ModelNotAvailableError, match=f"{name}: cannot load .* from '{tmp_path / 'none'}'"):
        make_agent(name, ROOMS, VOCAB, "nyuClass", model=str(tmp_path / "none")).scores(views(1)[0])
