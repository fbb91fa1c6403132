import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
REAL_HOUSE = SHARED_DATA / "mp3d_house" / "example_mp3d_scene.house"
ROOM_OBJECTS = SHARED_DATA / "mp3d_room_objects"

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
