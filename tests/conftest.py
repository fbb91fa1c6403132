import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
REAL_HOUSE = SHARED_DATA / "mp3d_house" / "example_mp3d_scene.house"
ROOM_OBJECTS = SHARED_DATA / "mp3d_room_objects"
REAL_DSG = SHARED_DATA / "real_dsg" / "uh2_apartment.dsg.json"

os.environ.setdefault("ROOMENV_CACHE", str(REPO / ".cache" / "roomenv"))


@pytest.fixture
def real_house() -> Path:
    if not REAL_HOUSE.is_file():
        pytest.skip("../shared/data/mp3d_house is absent")
    return REAL_HOUSE


@pytest.fixture
def room_objects() -> Path:
    if not ROOM_OBJECTS.is_dir():
        pytest.skip("../shared/data/mp3d_room_objects is absent")
    return ROOM_OBJECTS


@pytest.fixture
def real_dsg() -> Path:
    if not REAL_DSG.is_file():
        pytest.skip("../shared/data/real_dsg is absent")
    return REAL_DSG


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory) -> Path:
    """Two generated houses in the habitat layout (seeds 3: two levels, and 5)."""
    from roomenv.scene.mp3d import write_generated
    from roomenv.scene.procedural import generate_house

    root = tmp_path_factory.mktemp("houses")
    for seed in (3, 5):
        write_generated(generate_house(seed), root)
    return root


@pytest.fixture(scope="session")
def tiny_lm(tmp_path_factory) -> str:
    """A tiny random causal LM with the MiniLM word-piece tokenizer, saved like a user's model."""
    import torch
    from transformers import AutoTokenizer, LlamaConfig, LlamaForCausalLM

    from agents.models import minilm_path

    path = tmp_path_factory.mktemp("tiny-lm")
    tokenizer = AutoTokenizer.from_pretrained(minilm_path())
    torch.manual_seed(0)
    config = LlamaConfig(vocab_size=tokenizer.vocab_size, hidden_size=32, intermediate_size=64,
                         num_hidden_layers=2, num_attention_heads=4, num_key_value_heads=2,
                         max_position_embeddings=128, pad_token_id=tokenizer.pad_token_id)
    LlamaForCausalLM(config).save_pretrained(path)
    tokenizer.save_pretrained(path)
    return str(path)


def _tokenizer():
    from transformers import AutoTokenizer

    from agents.models import minilm_path

    return AutoTokenizer.from_pretrained(minilm_path())


VISION = dict(hidden_size=32, intermediate_size=37, num_hidden_layers=2, num_attention_heads=4, image_size=32,
              patch_size=8)


@pytest.fixture(scope="session")
def tiny_clip(tmp_path_factory):
    import torch
    from transformers import CLIPConfig, CLIPImageProcessor, CLIPModel

    path = tmp_path_factory.mktemp("tiny-clip")
    tokenizer = _tokenizer()
    torch.manual_seed(0)
    config = CLIPConfig(text_config=dict(vocab_size=tokenizer.vocab_size, hidden_size=32, intermediate_size=37,
                                         num_hidden_layers=2, num_attention_heads=4, max_position_embeddings=64,
                                         eos_token_id=tokenizer.sep_token_id, pad_token_id=tokenizer.pad_token_id),
                        vision_config=VISION, projection_dim=16)
    CLIPModel(config).save_pretrained(path)
    tokenizer.save_pretrained(path)
    CLIPImageProcessor(size={"shortest_edge": 32}, crop_size={"height": 32, "width": 32}).save_pretrained(path)
    return str(path)


@pytest.fixture(scope="session")
def tiny_blip(tmp_path_factory):
    import torch
    from transformers import BlipConfig, BlipForQuestionAnswering, BlipImageProcessor

    path = tmp_path_factory.mktemp("tiny-blip")
    tokenizer = _tokenizer()
    torch.manual_seed(0)
    config = BlipConfig(text_config=dict(vocab_size=tokenizer.vocab_size, hidden_size=32, intermediate_size=37,
                                         num_hidden_layers=2, num_attention_heads=4, encoder_hidden_size=32,
                                         max_position_embeddings=64, pad_token_id=tokenizer.pad_token_id,
                                         bos_token_id=tokenizer.cls_token_id, sep_token_id=tokenizer.sep_token_id),
                        vision_config=VISION)
    BlipForQuestionAnswering(config).save_pretrained(path)
    tokenizer.save_pretrained(path)
    BlipImageProcessor(size={"height": 32, "width": 32}).save_pretrained(path)
    return str(path)


@pytest.fixture(scope="session")
def tiny_blip2(tmp_path_factory):
    import torch
    from transformers import Blip2Config, Blip2ForConditionalGeneration, BlipImageProcessor, OPTConfig

    path = tmp_path_factory.mktemp("tiny-blip2")
    tokenizer = _tokenizer()
    torch.manual_seed(0)
    config = Blip2Config(
        vision_config=VISION,
        qformer_config=dict(vocab_size=tokenizer.vocab_size, hidden_size=32, intermediate_size=37,
                            num_hidden_layers=2, num_attention_heads=4, encoder_hidden_size=32),
        text_config=OPTConfig(vocab_size=tokenizer.vocab_size, hidden_size=32, ffn_dim=37, num_hidden_layers=2,
                              num_attention_heads=4, word_embed_proj_dim=32, max_position_embeddings=128,
                              pad_token_id=tokenizer.pad_token_id).to_dict(),
        num_query_tokens=4)
    Blip2ForConditionalGeneration(config).save_pretrained(path)
    tokenizer.save_pretrained(path)
    BlipImageProcessor(size={"height": 32, "width": 32}).save_pretrained(path)
    return str(path)


#: rooms per split in the tests that render the belief's partial views or choose a checkpoint
FEW_ROOMS = 10


@pytest.fixture
def few_rooms(monkeypatch) -> int:
    """``eval.policy_eval.episode_plan`` capped at the first FEW_ROOMS rooms of each split: the
    belief's partial views, its training and checkpoint selection run the same code on a seventh of
    the test split's 75 rooms (the suite's slowest tests rendered every one, several times over)."""
    from eval import policy_cli, policy_eval  # noqa: F401  (policy_cli first: it binds the uncapped plan)

    plan = policy_eval.episode_plan
    monkeypatch.setattr(policy_eval, "episode_plan", lambda env, starts, seed, rooms=None: plan(
        env, starts, seed, FEW_ROOMS if rooms is None else min(rooms, FEW_ROOMS)))
    return FEW_ROOMS
