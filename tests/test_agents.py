import numpy as np
import pytest

from agents import UnknownAgentError, make_agent
from roomenv.errors import ConfigError
from agents import language
from agents.base import NotFittedError
from agents.baselines import LogRegAgent, MajorityAgent
from agents.embedding_mlp import bootstrap_queries
from agents.informativeness import Informativeness
from agents.statistical import StatisticalAgent
from agents.subset_logreg import SubsetLogRegAgent
from roomenv import labels

ROOMS = labels.ROOM_LABELS
VOCAB = labels.vocabulary("nyuClass")
KITCHEN, BATHROOM, BEDROOM = (ROOMS.index(r) for r in ("kitchen", "bathroom", "bedroom"))


def obs(*names):
    hot = np.zeros(len(VOCAB), dtype=np.int8)
    hot[[VOCAB.index(n) for n in names]] = 1
    return {"objects": hot}


TOY = ([(obs("stove", "refrigerator", "door", "sink"), KITCHEN)] * 20
       + [(obs("toilet", "sink", "door", "towel"), BATHROOM)] * 20
       + [(obs("bed", "lamp", "door", "pillow"), BEDROOM)] * 20
       + [(obs("door", "picture"), ROOMS.index(r)) for r in ("hallway", "office", "lobby", "closet", "garage")
          for _ in range(20)])


@pytest.mark.parametrize("word,expected", [
    ("chair", "chairs"), ("shelf", "shelves"), ("bench", "benches"), ("washing machine", "washing machines"),
    ("stairs", "stairs"), ("clothes", "clothes"), ("shelves", "shelves"), ("gym equipment", "gym equipment"),
    ("chest of drawers", "chest of drawers"), ("blinds", "blinds"),
])
def test_plurals(word, expected):
    assert language.plural(word) == expected


def test_articles_and_lists():
    assert language.article("office") == "an office"
    assert language.article("kitchen") == "a kitchen"
    assert language.article("utility room") == "a utility room"
    assert language.join(["a", "b", "c"]) == "a, b, and c"
    assert language.join(["a", "b"]) == "a and b"


def test_informativeness_prefers_room_specific_objects():
    pairs = [(agent.object_names(o), y) for o, y in TOY for agent in [MajorityAgent(ROOMS, VOCAB)]]
    info = Informativeness.from_examples(pairs, VOCAB, len(ROOMS))
    assert info.select(["door", "stove", "unknown thing"], k=3) == ["stove", "door"]
    assert info.select(["door", "stove", "toilet"], k=1) in (["stove"], ["toilet"])


def test_bootstrap_queries_follow_the_paper():
    queries = bootstrap_queries(["a", "b", "c", "d", "e"])
    assert len(queries) == 2 + 6 + 24          # P(2,1) + P(3,2) + P(4,3)
    assert ("b", "a") in queries and ("d", "c", "b") in queries and ("e",) not in queries


@pytest.mark.parametrize("cls", [LogRegAgent, StatisticalAgent, SubsetLogRegAgent])
def test_trained_agents_learn_the_toy_rooms(cls, tmp_path):
    agent = cls(ROOMS, VOCAB, "nyuClass").fit(TOY)
    assert agent.act(obs("stove", "door")) == KITCHEN
    assert agent.act(obs("toilet")) == BATHROOM
    assert agent.act(obs("bed", "pillow")) == BEDROOM
    scores = agent.scores(obs("stove"))
    assert scores.shape == (23,) and np.all(np.isfinite(scores))
    assert np.exp(scores).sum() == pytest.approx(1.0, abs=1e-6)
    agent.save(tmp_path / "agent.pkl")
    again = cls.load(tmp_path / "agent.pkl")
    np.testing.assert_allclose(again.scores(obs("stove")), scores)


def test_subset_logreg_trains_on_small_subsets_and_routes_by_size():
    agent = SubsetLogRegAgent(ROOMS, VOCAB, "nyuClass", max_small=3, subsets_per_size=4)
    five = obs("stove", "refrigerator", "door", "sink", "chair")["objects"].astype(np.float32)
    rows, labels_, weights = agent.small_rooms(five[None], np.array([KITCHEN]))
    assert len(rows) == 4 + 4 + 4          # sizes 1, 2, 3: C(5,1)=5, C(5,2)=10, C(5,3)=10, 4 drawn each
    assert sorted(rows.sum(axis=1).tolist()) == [1] * 4 + [2] * 4 + [3] * 4
    assert np.all(rows <= five) and set(labels_) == {KITCHEN}
    assert weights.sum() == pytest.approx(1.0)
    again = SubsetLogRegAgent(ROOMS, VOCAB, "nyuClass", max_small=3, subsets_per_size=4)
    np.testing.assert_array_equal(again.small_rooms(five[None], np.array([KITCHEN]))[0], rows)
    two = SubsetLogRegAgent(ROOMS, VOCAB, "nyuClass").small_rooms(
        obs("toilet", "sink")["objects"].astype(np.float32)[None], np.array([BATHROOM]))[0]
    assert len(two) == 3                    # a room already small counts as itself (and its parts)

    agent.fit(TOY)
    small, large = obs("stove", "door"), obs("stove", "refrigerator", "door", "sink")
    np.testing.assert_allclose(np.exp(agent.scores(small))[agent.small_model.classes_],
                               agent.small_model.predict_proba(small["objects"][None])[0], atol=1e-6)
    np.testing.assert_allclose(np.exp(agent.scores(large))[agent.model.classes_],
                               agent.model.predict_proba(large["objects"][None])[0], atol=1e-6)
    with pytest.raises(ValueError, match="max_small must be at least 1, got 0"):
        SubsetLogRegAgent(ROOMS, VOCAB, max_small=0)


def test_subset_logreg_beats_logreg_on_small_real_rooms(room_objects):
    """Val rooms cut to 1-3 random objects (Matterport3D test rooms can be that small)."""
    import json

    vocab = labels.vocabulary("mpcat40")

    def load(name):
        rows = [json.loads(line) for line in (room_objects / name).read_text().splitlines()]
        return [(r["objects"], ROOMS.index(r["room"])) for r in rows]

    def hot(names):
        h = np.zeros(len(vocab), dtype=np.int8)
        h[[vocab.index(n) for n in names]] = 1
        return {"objects": h}

    train = [(hot(o), y) for o, y in load("mpcat40_train.jsonl")]
    rng = np.random.default_rng(0)
    val = load("mpcat40_val.jsonl")
    small = [(hot(rng.choice(o, size=min(len(o), int(rng.integers(1, 4))), replace=False)), y) for o, y in val]
    plain = LogRegAgent(ROOMS, vocab, "mpcat40").fit(train)
    subset = SubsetLogRegAgent(ROOMS, vocab, "mpcat40", subsets_per_size=10).fit(train)
    accuracy = lambda agent, rooms: np.mean([agent.act(o) == y for o, y in rooms])  # noqa: E731
    assert accuracy(subset, small) >= accuracy(plain, small) + 0.05
    full = [(hot(o), y) for o, y in val]
    assert [subset.act(o) for o, _ in full] == [plain.act(o) for o, _ in full]   # same whole-room model


def test_majority_and_unknown_agents():
    agent = MajorityAgent(ROOMS, VOCAB).fit(TOY[:30])
    assert agent.act(obs("bed")) == KITCHEN
    with pytest.raises(UnknownAgentError, match="unknown agent 'gpt9'"):
        make_agent("gpt9", ROOMS, VOCAB, "nyuClass")


def test_statistical_with_k_informative_objects():
    agent = StatisticalAgent(ROOMS, VOCAB, k=1).fit(TOY)
    assert agent.act(obs("door", "stove")) == KITCHEN


def brute_force_scores(agent, prefix):
    """log P(" a(n) label" | prefix) by scoring each full sentence separately."""
    import torch

    tokenizer, model = agent.lm()
    result = []
    for label in ROOMS:
        ids = tokenizer(prefix, return_tensors="pt")["input_ids"]
        cont = tokenizer(" " + language.article(label), add_special_tokens=False)["input_ids"]
        full = torch.cat([ids, torch.tensor([cont])], dim=1)
        with torch.no_grad():
            logp = torch.log_softmax(model(full).logits[0], dim=-1)
        result.append(sum(float(logp[ids.shape[1] + i - 1, t]) for i, t in enumerate(cont)))
    return np.array(result)


def test_zero_shot_lm_one_pass_scoring_matches_full_scoring(tiny_lm):
    from agents.zero_shot_lm import ZeroShotLMAgent

    agent = ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass", model=tiny_lm, dtype="float32").fit(TOY)
    prefix = agent.prompt(["stoves", "sinks", "doors"])
    np.testing.assert_allclose(agent.label_scores(prefix), brute_force_scores(agent, prefix), atol=1e-4)
    scores = agent.scores(obs("stove", "refrigerator", "door", "sink"))
    assert scores.shape == (23,) and np.all(np.isfinite(scores))
    chosen = agent.chosen_objects(obs("stove", "refrigerator", "door", "sink"))
    assert len(chosen) == 3 and "door" not in chosen      # the least informative object is left out
    half = ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass", model=tiny_lm, dtype="bfloat16").fit(TOY)
    np.testing.assert_allclose(half.label_scores(prefix), agent.label_scores(prefix), atol=0.1)


def test_token_tree_reads_shared_words_once():
    from agents.lm_scoring import token_tree

    # " a living room", " a laundry room", " an office": the LM reads " a", " a living",
    # " a laundry" and " an" once each, never a continuation's last token
    assert token_tree([[1, 2, 3], [1, 4, 3], [5, 6], [7]]) == {(1,): 0, (1, 2): 1, (1, 4): 2, (5,): 3}


def test_zero_shot_lm_proxy_informativeness(tiny_lm):
    from agents.zero_shot_lm import ZeroShotLMAgent

    agent = ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass", model=tiny_lm, informativeness="proxy", calibrate=True)
    chosen = agent.chosen_objects(obs("stove", "door", "bed", "lamp"))
    assert len(chosen) == 3 and set(chosen) <= {"stove", "door", "bed", "lamp"}
    assert np.all(np.isfinite(agent.scores(obs("stove", "door"))))


def test_zero_shot_lm_needs_fit_for_ground_truth_objects(tiny_lm):
    from agents.zero_shot_lm import ZeroShotLMAgent

    with pytest.raises(RuntimeError, match="needs fit"):
        ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass", model=tiny_lm).scores(obs("stove"))
    with pytest.raises(ValueError, match="informativeness must be"):
        ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass", informativeness="oracle")
    with pytest.raises(ValueError, match=r"dtype must be one of \['auto', 'float32', 'bfloat16'\], got 'int8'"):
        ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass", dtype="int8")


def test_auto_dtype_picks_bfloat16_only_on_cpus_with_bf16_units(monkeypatch):
    from agents import models

    assert models.cpu_has_bf16_units("flags : fpu avx2 avx512f avx512_bf16 amx_tile") is True
    assert models.cpu_has_bf16_units("flags : fpu avx2 amx_bf16") is True
    assert models.cpu_has_bf16_units("flags : fpu avx2 avx512f") is False
    monkeypatch.setattr(models, "cpu_has_bf16_units", lambda: True)
    assert models.resolve_dtype("auto") == "bfloat16"
    monkeypatch.setattr(models, "cpu_has_bf16_units", lambda: False)
    assert models.resolve_dtype("auto") == "float32"
    assert models.resolve_dtype("bfloat16") == "bfloat16"


def test_missing_model_path_is_a_clear_error(tmp_path):
    from agents.models import ModelNotAvailableError, load_causal_lm

    with pytest.raises(ModelNotAvailableError, match="cannot load causal LM"):
        load_causal_lm(str(tmp_path / "no-model"))


@pytest.mark.slow
def test_embedding_mlp_learns_toy_rooms(tmp_path):
    from agents.embedding_mlp import EmbeddingMLPAgent

    agent = EmbeddingMLPAgent(ROOMS, VOCAB, "nyuClass", epochs=40).fit(TOY)
    assert agent.act(obs("stove", "refrigerator")) == KITCHEN
    assert agent.act(obs("toilet", "towel")) == BATHROOM
    assert agent.sentence(("stove", "sink")) == "This room contains stove and sink."
    agent.save(tmp_path / "mlp.pkl")
    again = EmbeddingMLPAgent.load(tmp_path / "mlp.pkl")
    np.testing.assert_allclose(again.scores(obs("bed")), agent.scores(obs("bed")), atol=1e-6)


@pytest.mark.slow
def test_smollm2_zero_shot_on_real_rooms(room_objects):
    """The default offline LM (SmolLM2-135M) well above chance on held-out Matterport3D rooms."""
    import json

    from agents.zero_shot_lm import ZeroShotLMAgent

    def load(name):
        rows = [json.loads(line) for line in (room_objects / name).read_text().splitlines()]
        return [(obs(*r["objects"]), ROOMS.index(r["room"])) for r in rows]

    agent = ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass").fit(load("nyuClass_train.jsonl"))
    val = load("nyuClass_val.jsonl")[:40]
    accuracy = np.mean([agent.act(o) == y for o, y in val])
    assert accuracy >= 0.35


def test_graphsage_learns_toy_rooms_with_and_without_positions():
    from agents.graphsage import GraphSageAgent

    def structured(o, far=False):
        names = [VOCAB[i] for i in np.flatnonzero(o["objects"])]
        labels_ = np.full(8, -1)
        labels_[: len(names)] = [VOCAB.index(n) for n in names]
        mask = (labels_ >= 0).astype(np.int8)
        positions = np.zeros((8, 3), np.float32)
        positions[: len(names), 0] = np.arange(len(names)) * (3.0 if far else 0.5)
        return {"object_labels": labels_, "object_mask": mask, "object_positions": positions}

    examples = [(structured(o), y) for o, y in TOY]
    agent = GraphSageAgent(ROOMS, VOCAB, "nyuClass", epochs=150, max_objects=8).fit(examples)
    assert agent.act(structured(obs("stove", "refrigerator", "door"))) == KITCHEN
    assert agent.act(structured(obs("toilet", "towel", "door"), far=True)) == BATHROOM
    plain = GraphSageAgent(ROOMS, VOCAB, "nyuClass", epochs=150).fit(TOY)   # multi-hot only: star graph
    assert plain.act(obs("bed", "pillow")) == BEDROOM


def structured_obs(names, positions=None, size=(4.0, 3.0, 2.5)):
    labels_ = np.full(8, -1)
    labels_[: len(names)] = [VOCAB.index(n) for n in names]
    pos = np.zeros((8, 3), np.float32)
    if positions is not None:
        pos[: len(names)] = positions
    return {"object_labels": labels_, "object_mask": (labels_ >= 0).astype(np.int8),
            "object_positions": pos, "room_size": np.array(size, np.float32)}


STRUCTURED_TOY = ([(structured_obs(["stove", "refrigerator", "door"]), KITCHEN),
                   (structured_obs(["toilet", "towel", "door"]), BATHROOM),
                   (structured_obs(["bed", "pillow", "door"]), BEDROOM)] * 6
                  + [(structured_obs(["door", "picture"]), ROOMS.index(r))
                     for r in ("hallway", "office", "lobby", "closet", "garage", "gym") for _ in range(6)])


def test_structured_lm_serialisation_and_ablations(tiny_lm):
    from agents.structured_lm import StructuredLMAgent

    agent = StructuredLMAgent(ROOMS, VOCAB, "nyuClass", model=tiny_lm, epochs=1).fit(STRUCTURED_TOY)
    entropy = np.ones(len(VOCAB))
    entropy[VOCAB.index("stove")] = 0.1                  # stove says more than door: listed first
    agent.informativeness = Informativeness(VOCAB, entropy, "test")
    room = structured_obs(["door", "stove"], positions=[[1.23456, -0.5, 0.0], [0.1, 0.2, 0.3]])
    text = agent.serialise(room)
    assert text == ("Room size: 4.000 x 3.000 x 2.500. Objects: stove at (0.100, 0.200, 0.300), "
                    "door at (1.235, -0.500, 0.000). Room type:")
    assert agent.variant(room) == "size, positions"
    agent.use_size, agent.use_positions = False, False
    assert agent.serialise(room) == "Objects: stove, door. Room type:"
    language_only = {k: room[k] for k in ("object_labels", "object_mask")}
    agent.use_size, agent.use_positions = True, True
    assert agent.variant(language_only) == "no size, no positions"
    scores = agent.scores(room)
    assert scores.shape == (23,) and np.exp(scores).sum() == pytest.approx(1.0)


def test_structured_lm_fine_tuning_learns(tiny_lm, tmp_path):
    from agents.structured_lm import StructuredLMAgent

    agent = StructuredLMAgent(ROOMS, VOCAB, "nyuClass", model=tiny_lm, epochs=12, lr=1e-2, train_layers=None)
    agent.fit(STRUCTURED_TOY)
    probes = [(["stove", "refrigerator", "door"], KITCHEN), (["toilet", "towel", "door"], BATHROOM),
              (["bed", "pillow", "door"], BEDROOM)]
    assert sum(agent.act(structured_obs(names)) == y for names, y in probes) >= 2
    agent.save(tmp_path / "structured.pkl")
    again = StructuredLMAgent.load(tmp_path / "structured.pkl")
    room = structured_obs(["toilet", "towel", "door"])
    np.testing.assert_allclose(again.scores(room), agent.scores(room), atol=1e-5)


def test_structured_lm_with_a_tiny_t5(tmp_path_factory):
    import torch
    from transformers import AutoTokenizer, T5Config, T5ForConditionalGeneration

    from agents.models import minilm_path
    from agents.structured_lm import StructuredLMAgent

    path = tmp_path_factory.mktemp("tiny-t5")
    tokenizer = AutoTokenizer.from_pretrained(minilm_path())
    torch.manual_seed(0)
    config = T5Config(vocab_size=tokenizer.vocab_size, d_model=32, d_kv=8, d_ff=64, num_layers=1,
                      num_decoder_layers=1, num_heads=2, pad_token_id=tokenizer.pad_token_id,
                      decoder_start_token_id=tokenizer.pad_token_id, eos_token_id=tokenizer.sep_token_id)
    T5ForConditionalGeneration(config).save_pretrained(path)
    tokenizer.save_pretrained(path)
    kitchen = structured_obs(["stove", "refrigerator", "door"])
    agent = StructuredLMAgent(ROOMS, VOCAB, "nyuClass", model=str(path), epochs=0, train_layers=1)
    before = agent.fit(STRUCTURED_TOY).scores(kitchen)[KITCHEN]
    agent = StructuredLMAgent(ROOMS, VOCAB, "nyuClass", model=str(path), epochs=8, lr=1e-2, train_layers=1)
    after = agent.fit(STRUCTURED_TOY).scores(kitchen)
    assert np.all(np.isfinite(after)) and after[KITCHEN] > before + 0.5   # fine-tuning moved towards kitchen


@pytest.mark.slow
def test_zero_shot_embedding_and_ensemble(tiny_lm):
    from agents import make_agent

    agent = make_agent("zero-shot-embedding", ROOMS, VOCAB, "nyuClass").fit(TOY)
    assert agent.act(obs("toilet", "towel", "sink")) == BATHROOM
    assert agent.act(obs("stove", "refrigerator")) == KITCHEN
    # one wording, k = 1: the scores are the cosine of the most informative object's name and
    # each label's name, over the temperature, as log-probabilities
    single = make_agent("zero-shot-embedding", ROOMS, VOCAB, "nyuClass", ks=[1], queries=["{objects}"],
                        labels=["{name}"], temperature=0.1).fit(TOY)
    best = single.informativeness.select(["stove", "door"], 1)
    assert best == ["stove"]
    vectors = single._embed(["stove", *ROOMS])
    cosine = vectors[1:] @ vectors[0] / 0.1
    np.testing.assert_allclose(single.scores(obs("stove", "door")), cosine - np.log(np.exp(cosine).sum()),
                               atol=1e-5)
    with pytest.raises(ValueError, match="at least one k"):
        make_agent("zero-shot-embedding", ROOMS, VOCAB, "nyuClass", ks=[])
    ensemble = make_agent("zero-shot-ensemble", ROOMS, VOCAB, "nyuClass", model=tiny_lm, weight=0.5).fit(TOY)
    room = obs("toilet", "towel", "sink")
    scores = ensemble.scores(room)
    assert scores.shape == (23,) and np.exp(scores).sum() == pytest.approx(1.0)
    from agents.base import log_softmax

    expected = log_softmax(ensemble.lm_agent.scores(room) + 0.5 * ensemble.embedding_agent.scores(room))
    np.testing.assert_allclose(scores, expected)


def test_ensemble_is_the_weighted_mean_of_its_members(tmp_path):
    from agents.base import log_softmax
    from agents.ensemble import EnsembleAgent

    agent = make_agent("ensemble", ROOMS, VOCAB, "nyuClass", members=["logreg", "statistical"],
                       weights=[3, 1]).fit(TOY)
    room = obs("stove", "sink", "door")
    logreg, statistical = (m.scores(room) for m in agent.members)
    np.testing.assert_allclose(agent.scores(room), log_softmax(0.75 * logreg + 0.25 * statistical))
    assert agent.act(room) == KITCHEN
    agent.save(tmp_path / "ensemble.pkl")
    np.testing.assert_allclose(EnsembleAgent.load(tmp_path / "ensemble.pkl").scores(room), agent.scores(room))
    with pytest.raises(ValueError, match="one positive weight each"):
        make_agent("ensemble", ROOMS, VOCAB, "nyuClass", members=["logreg"], weights=[1, 2])
    with pytest.raises(ValueError, match="one positive weight each"):
        make_agent("ensemble", ROOMS, VOCAB, "nyuClass", members=["logreg", "statistical"], weights=[1, -1])
    with pytest.raises(UnknownAgentError, match="oracle"):
        make_agent("ensemble", ROOMS, VOCAB, "nyuClass", members=["logreg", "oracle"])
    with pytest.raises(ValueError, match=r"\['color-histogram'\] read rendered views"):
        make_agent("ensemble", ROOMS, VOCAB, "nyuClass", members=["logreg", "color-histogram"])


def test_unknown_agent_option_names_the_option():
    with pytest.raises(ValueError, match=r"agent 'logreg' has no option\(s\) \['CC'\]; its options: \['C', 'seed'\]"):
        make_agent("logreg", ROOMS, VOCAB, "nyuClass", CC=1)
    assert make_agent("statistical-k3", ROOMS, VOCAB, "nyuClass", seed=3).seed == 3


@pytest.mark.parametrize("name, options, message", [
    ("logreg", {"C": -1}, "option 'C' must be positive (an inverse regularisation strength), got -1"),
    ("logreg", {"C": "strong"}, "option 'C' must be a number, got 'strong'"),
    ("logreg", {"seed": 1.5}, "option 'seed' must be a whole number, got 1.5"),
    ("fused", {"object_C": 0}, "option 'object_C' must be positive"),
    ("graphsage", {"progress": "yes"}, "option 'progress' must be true or false, got 'yes'"),
    ("graphsage", {"epochs": 2.5}, "option 'epochs' must be a whole number, got 2.5"),
    ("random", {"seed": -1}, "option 'seed' must not be negative, got -1"),
    ("logreg", {"C": float("inf")}, "option 'C' must be a finite number, got inf"),
    ("zero-shot-embedding", {"temperature": float("nan")}, "option 'temperature' must be a finite number, got nan"),
    ("ensemble", {"members": "logreg"}, "option 'members' must be a list, got 'logreg'"),
    ("zero-shot-embedding", {"ks": [1, 2.5]}, "option 'ks' must be a list of whole numbers, got [1, 2.5]"),
    ("clip", {"prompts": 3}, "option 'prompts' must be a list, got 3"),
])
def test_agent_option_of_the_wrong_type_or_sign_is_refused_before_training(name, options, message):
    with pytest.raises(ConfigError) as error:
        make_agent(name, ROOMS, VOCAB, "nyuClass", **options)
    assert f"agent {name!r} {message}" in str(error.value)


@pytest.mark.parametrize("name, options, message", [
    ("ensemble", {"weights": 2}, "ensemble weights must be a list of numbers, one per member, got 2"),
    ("ensemble", {"weights": ["1", "2"]}, "ensemble weights must be a list of numbers"),
    ("ensemble", {"weights": [float("nan"), 1.0]}, "ensemble weights must be finite, got [nan, 1.0]"),
    ("ensemble", {"member_options": {"logreg": 0.3}}, "ensemble member_options must map member names to their options"),
    ("visible-objects", {"agent_options": "C=1"}, "visible-objects agent_options must be a JSON object of "
                                                   "subset-logreg's options, got 'C=1'"),
    ("zero-shot-embedding", {"ks": [0, 3]}, "zero-shot-embedding ks must be object counts of at least 1, got [0, 3]"),
    ("zero-shot-embedding", {"temperature": 0.0}, "zero-shot-embedding temperature must be positive, got 0.0"),
    ("zero-shot-embedding", {"queries": ["A room."]}, "queries wording 'A room.' names none of {objects}"),
    ("zero-shot-embedding", {"labels": ["{room}"]}, "labels wording '{room}' does not format with {label}, {name} "
                                                    "(KeyError: 'room')"),
])
def test_agent_options_that_would_fail_late_or_silently_are_refused_when_built(name, options, message):
    """Before: a TypeError or AttributeError from inside the agent, or (ks [0], a wording without
    {objects}) the same sentence for every room, scored without complaint."""
    with pytest.raises(ConfigError) as error:
        make_agent(name, ROOMS, VOCAB, "nyuClass", **options)
    assert message in str(error.value)


@pytest.mark.parametrize("options, message", [
    ({"ks": ["a"]}, "ks must be object counts of at least 1, got ['a']"),
    ({"ks": 3}, "ks must be a list, got 3"),
    ({"ks": [True]}, "ks must be object counts of at least 1, got [True]"),
    ({"queries": "{objects}"}, "queries must be a list, got '{objects}'"),
    ({"labels": [3]}, "queries and labels must be lists of strings"),
    ({"temperature": "hot"}, "zero-shot-embedding temperature must be a number, got 'hot'"),
])
def test_zero_shot_embedding_built_directly_checks_its_own_options(options, message):
    """Built as a class (not through make_agent's option check), bad values were a TypeError from
    min() or str.format, or (a lone string of queries) split into one-letter wordings."""
    from agents.zero_shot_embedding import ZeroShotEmbeddingAgent

    with pytest.raises(ConfigError) as error:
        ZeroShotEmbeddingAgent(ROOMS, VOCAB, "nyuClass", **options)
    assert message in str(error.value)


@pytest.mark.parametrize("name", ["majority", "logreg", "logreg-nearby", "logreg-in-room", "subset-logreg",
                                  "statistical", "graphsage", "ensemble"])
def test_a_trained_agent_asked_for_scores_before_fit_says_so(name):
    agent = make_agent(name, ROOMS, VOCAB, "nyuClass")
    observation = {"objects": np.eye(len(VOCAB), dtype=np.float32)[0], "seen_distance": np.ones(len(VOCAB), np.float32),
                   "seen_in_room": np.ones(len(VOCAB), np.float32)}
    with pytest.raises(NotFittedError, match=r"needs fit\(training examples\) first"):
        agent.scores(observation)


def test_visible_objects_without_its_key_names_it():
    agent = make_agent("visible-objects", ROOMS, VOCAB, "nyuClass")
    with pytest.raises(ConfigError, match=r"reads 'visible_objects' .* has only \['objects'\]"):
        agent.scores({"objects": np.zeros(len(VOCAB), np.float32)})


def test_agent_options_of_the_right_type_pass():
    assert make_agent("logreg", ROOMS, VOCAB, "nyuClass", C=2, seed=3).C == 2    # an int is a number
    assert make_agent("logreg", ROOMS, VOCAB, "nyuClass", C=np.float32(0.5), seed=np.int64(3)).seed == 3   # numpy's
    assert make_agent("statistical", ROOMS, VOCAB, "nyuClass", k=None).seed == 0


def test_statistical_k_changes_the_answer():
    # stove, towel and toilet each occur in one room type (equal entropy, ties alphabetical): with
    # k = 1 only the stove counts (kitchen); with all objects, towel and toilet outvote it (bathroom)
    room = obs("stove", "towel", "toilet")
    assert StatisticalAgent(ROOMS, VOCAB, k=1).fit(TOY).act(room) == KITCHEN
    assert StatisticalAgent(ROOMS, VOCAB, k=None).fit(TOY).act(room) == BATHROOM
    with pytest.raises(ValueError, match="k must be a positive integer"):
        StatisticalAgent(ROOMS, VOCAB, k=0)


PEAKS = {"stoves": ("kitchen", 6.0), "beds": ("bedroom", 3.0), "lamps": ("bedroom", 1.0)}
PRIOR = np.linspace(-1.0, 1.0, len(ROOMS))


def stub_label_scores(prefix):
    """LM scores of each label after a prefix, by hand: peaked for stoves, flat for doors."""
    from agents.zero_shot_lm import EMPTY_PREFIX

    if prefix == EMPTY_PREFIX:
        return PRIOR.copy()
    raw = np.zeros(len(ROOMS))
    for word, (room, height) in PEAKS.items():
        if word in prefix:
            raw[ROOMS.index(room)] += height
    return raw


def test_zero_shot_lm_proxy_orders_objects_by_the_lm_entropy_and_calibrates():
    from agents.base import log_softmax
    from agents.zero_shot_lm import ZeroShotLMAgent

    agent = ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass", informativeness="proxy", calibrate=True)
    agent.label_scores = stub_label_scores
    room = obs("stove", "door", "bed", "lamp")
    assert agent.chosen_objects(room) == ["stove", "bed", "lamp"]     # ascending entropy, the flat door left out
    raw = stub_label_scores(agent.prompt(["stove", "bed", "lamp"]))
    np.testing.assert_allclose(agent.scores(room), log_softmax(raw - PRIOR))
    plain = ZeroShotLMAgent(ROOMS, VOCAB, "nyuClass", informativeness="proxy", calibrate=False)
    plain.label_scores = stub_label_scores
    np.testing.assert_allclose(plain.scores(room), log_softmax(raw))


def test_graphsage_graph_links_objects_within_the_radius_only():
    from agents.graphsage import GraphSageAgent, _graph

    agent = GraphSageAgent(ROOMS, VOCAB, "nyuClass", max_objects=4)
    ids = np.array([VOCAB.index("bed"), VOCAB.index("lamp"), VOCAB.index("desk"), -1])
    positions = np.array([[0, 0, 0], [0.6, 0, 0], [2.0, 0, 0], [0, 0, 0]], np.float32)
    room = {"object_labels": ids, "object_mask": (ids >= 0).astype(np.int8), "object_positions": positions}
    features, adjacency = _graph(agent, room, 4, 1.0)
    assert features.shape == (5, len(VOCAB)) and features[1, VOCAB.index("bed")] == 1 and not features[0].any()
    np.testing.assert_array_equal(adjacency[0], [0, 1, 1, 1, 0])       # the room links every object
    np.testing.assert_array_equal(adjacency[1:4, 1:4], [[0, 1, 0], [1, 0, 0], [0, 0, 0]])  # bed-lamp 0.6 m
