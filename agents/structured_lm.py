"""The paper's structured-language method: a fine-tuned LM reads a serialised room and scores every
room label.

Serialisation (as in the paper): the room's size (x, y, z bounding-box lengths) and each object's
label and position relative to the room centre, rounded to 3 decimals. Ablations drop the room size
(``room_size=False``) and/or the positions (``positions=False``); a source without geometry
(room->object lists) always runs the no-position, no-size variant (``variant`` says which ran).

The paper fine-tunes T5 (AdamW lr 1e-4, 5 epochs, batch 2, rooms with >100 objects omitted). No T5
weights exist offline, so the default fine-tunes the offline causal LM (SmolLM2-135M) and scores
" <label>" after "... Room type:". To train within 30 minutes on 2 CPU cores the default keeps the
12 most informative objects, trains only the last 4 transformer blocks, for 2 epochs at lr 2e-4,
batch 8. ``paper=True`` selects the paper's configuration (all objects up to 100, all weights,
5 epochs, batch 2, lr 1e-4) for machines with a GPU. Any causal or encoder-decoder (T5) model can
be given by path or hub id.
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from agents.base import Agent, NotFittedError, log_softmax
from agents.lm_scoring import pad_batch, continuation_logprobs
from agents.models import resolve_causal_lm
from roomenv.errors import ConfigError

PROMPT_END = " Room type:"


class StructuredLMAgent(Agent):
    name = "structured-lm"
    needs = ("object_labels", "object_mask")
    trainable = True
    transient = ("_model",)

    def __init__(self, *args, model: str | None = None, room_size: bool = True, positions: bool = True,
                 max_objects: int = 12, epochs: int = 2, lr: float = 2e-4, batch_size: int = 8,
                 train_layers: int | None = 4, paper: bool = False, progress: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self.progress = bool(progress)
        if paper:
            max_objects, epochs, lr, batch_size, train_layers = 100, 5, 1e-4, 2, None
        self.model_name, self.use_size, self.use_positions = model, room_size, positions
        self.max_objects, self.epochs, self.lr, self.batch_size = max_objects, epochs, lr, batch_size
        self.train_layers = train_layers
        self._model = None
        self.trained_state = None

    # -------------------------------------------------------------- text
    def serialise(self, obs) -> str:
        mask = np.asarray(obs["object_mask"]).astype(bool)
        labels = [self.object_vocabulary[i] for i in np.asarray(obs["object_labels"])[mask]]
        positions = np.asarray(obs["object_positions"])[mask] if "object_positions" in obs else None
        items = list(zip(labels, positions if positions is not None else [None] * len(labels)))
        rank = {name: i for i, name in enumerate(self.informativeness.select(labels, None))}
        items.sort(key=lambda item: (rank.get(item[0], len(rank)), item[0]))
        items = items[: self.max_objects]
        parts = []
        if self.use_size and "room_size" in obs:
            x, y, z = np.round(np.asarray(obs["room_size"], dtype=float), 3)
            parts.append(f"Room size: {x:.3f} x {y:.3f} x {z:.3f}.")
        if self.use_positions and positions is not None:
            objects = ", ".join(f"{name} at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f})" for name, p in items)
        else:
            objects = ", ".join(name for name, _ in items)
        parts.append(f"Objects: {objects or 'none'}.")
        return " ".join(parts) + PROMPT_END

    def variant(self, obs) -> str:
        pieces = ["size" if self.use_size and "room_size" in obs else "no size",
                  "positions" if self.use_positions and "object_positions" in obs else "no positions"]
        return ", ".join(pieces)

    # -------------------------------------------------------------- model
    def _load(self):
        if self._model is None:
            import torch
            from transformers import AutoConfig, AutoModelForCausalLM, AutoModelForSeq2SeqLM, AutoTokenizer

            path = resolve_causal_lm(self.model_name)
            config = AutoConfig.from_pretrained(path)
            cls = AutoModelForSeq2SeqLM if config.is_encoder_decoder else AutoModelForCausalLM
            tokenizer = AutoTokenizer.from_pretrained(path)
            model = cls.from_pretrained(path, dtype=torch.float32)
            if self.trained_state is not None:
                model.load_state_dict(self.trained_state, strict=False)
            model.eval()
            self._model = (tokenizer, model)
            self._targets = [tokenizer(" " + label, add_special_tokens=False)["input_ids"] for label in self.room_labels]
            if config.is_encoder_decoder:
                self._targets = [tokenizer(label)["input_ids"] for label in self.room_labels]
        return self._model

    def _trainable(self, model):
        for parameter in model.parameters():
            parameter.requires_grad = self.train_layers is None
        if self.train_layers is not None:
            layers = _blocks(model)
            for block in layers[-self.train_layers:]:
                for parameter in block.parameters():
                    parameter.requires_grad = True
        return [p for p in model.parameters() if p.requires_grad]

    def fit(self, examples):
        import torch

        names = [[self.object_vocabulary[i] for i in np.asarray(o["object_labels"])[np.asarray(o["object_mask"]).astype(bool)]]
                 for o, _ in examples]
        self.informativeness = self.informativeness_from(examples)
        tokenizer, model = self._load()
        seq2seq = model.config.is_encoder_decoder
        data = [(self.serialise(o), y) for (o, y), n in zip(examples, names) if len(n) <= 100]
        params = self._trainable(model)
        optimiser = torch.optim.AdamW(params, lr=self.lr)
        generator = np.random.default_rng(self.seed)
        torch.manual_seed(self.seed)
        model.train()
        steps = self.epochs * ((len(data) + self.batch_size - 1) // self.batch_size)
        with tqdm(total=steps, desc=f"{self.name} fine-tuning", disable=not self.progress, leave=False) as bar:
            for _ in range(self.epochs):
                order = generator.permutation(len(data))
                for start in range(0, len(order), self.batch_size):
                    batch = [data[i] for i in order[start:start + self.batch_size]]
                    loss = _loss(tokenizer, model, batch, self._targets, seq2seq)
                    optimiser.zero_grad()
                    loss.backward()
                    optimiser.step()
                    bar.update(1)
                    bar.set_postfix(loss=f"{loss.item():.3f}")
        model.eval()
        trainable = {n for n, p in model.named_parameters() if p.requires_grad}
        self.trained_state = {n: p.detach().clone() for n, p in model.state_dict().items() if n in trainable}
        self.n_training_rooms = len(data)
        return self

    def scores(self, obs):
        if self.trained_state is None:
            raise NotFittedError("structured-lm needs fit(training examples) first")
        tokenizer, model = self._load()
        ids = tokenizer(self.serialise(obs), return_tensors="pt")["input_ids"]
        return log_softmax(continuation_logprobs(model, ids, self._targets))


def _blocks(model):
    for path in ("model.layers", "transformer.h", "decoder.block", "model.decoder.layers"):
        node = model
        try:
            for part in path.split("."):
                node = getattr(node, part)
            return list(node)
        except AttributeError:
            continue
    raise ConfigError(f"cannot find the transformer blocks of {type(model).__name__}; use train_layers=None")


def _loss(tokenizer, model, batch, targets, seq2seq: bool):
    """LM loss on the right label's tokens only."""
    import torch

    if seq2seq:
        enc = tokenizer([text for text, _ in batch], return_tensors="pt", padding=True)
        labels, _ = pad_batch([targets[y] for _, y in batch], -100)
        return model(**enc, labels=labels).loss
    rows = [tokenizer(text)["input_ids"] + targets[y] for text, y in batch]
    ids, mask = pad_batch(rows, tokenizer.pad_token_id if tokenizer.pad_token_id is not None else 0)
    labels = torch.full_like(ids, -100)
    for row, (text, y) in enumerate(batch):
        n = len(rows[row])
        labels[row, n - len(targets[y]):n] = ids[row, n - len(targets[y]):n]
    return model(input_ids=ids, attention_mask=mask, labels=labels).loss
