"""Zero-shot CLIP (or SigLIP): the cosine similarity of each view's image embedding and each room
label's text embedding ("a photo of a {room}.", or prompts of your own, averaged), as in the
paper. Weights: a local path or hub id (none ships in a registry package reachable here)."""

from __future__ import annotations

import numpy as np

from agents import language
from agents.base import Agent, log_softmax
from agents.models import load_vision_language_model
from roomenv.errors import ConfigError

PROMPTS = ("a photo of {article}.",)


class CLIPAgent(Agent):
    name = "clip"
    needs = ("rgb",)
    transient = ("_model", "_text")

    def __init__(self, *args, model: str | None = None, prompts=PROMPTS, **kwargs):
        super().__init__(*args, **kwargs)
        prompts = tuple(prompts)
        if not prompts or not all(isinstance(p, str) and ("{room}" in p or "{article}" in p) for p in prompts):
            raise ConfigError(f"clip prompts must be strings with {{room}} or {{article}}, got {list(prompts)}")
        self.model_name, self.prompts = model, prompts
        self._model = self._text = None

    def model(self):
        if self._model is None:
            self._model = load_vision_language_model(self.model_name, "AutoModel", self.name)
        return self._model

    def prompt_texts(self, room: str) -> list[str]:
        return [p.format(room=room, article=language.article(room)) for p in self.prompts]

    def text_embeddings(self):
        """(labels, dim) unit vectors: each label's prompts embedded, averaged, normalised."""
        if self._text is None:
            import torch

            tokenizer, _, network = self.model()
            rows = []
            for room in self.room_labels:
                tokens = tokenizer(self.prompt_texts(room), padding="max_length", truncation=True,
                                   max_length=getattr(network.config.text_config, "max_position_embeddings", 64),
                                   return_tensors="pt")
                with torch.no_grad():
                    embedding = _as_tensor(network.get_text_features(**tokens))
                embedding = torch.nn.functional.normalize(embedding, dim=-1).mean(0)
                rows.append(torch.nn.functional.normalize(embedding, dim=0))
            self._text = torch.stack(rows)
        return self._text

    def batch_scores(self, observations) -> np.ndarray:
        import torch

        _, processor, network = self.model()
        text = self.text_embeddings()
        pixels = processor(images=[np.asarray(i) for i in self.images(observations, "rgb")], return_tensors="pt")["pixel_values"]
        with torch.inference_mode():
            images = torch.nn.functional.normalize(_as_tensor(network.get_image_features(pixel_values=pixels)), dim=-1)
            scale = network.logit_scale.exp() if hasattr(network, "logit_scale") else torch.tensor(100.0)
            logits = scale * images @ text.T
        return np.stack([log_softmax(row) for row in logits.float().numpy()])

    def scores(self, obs) -> np.ndarray:
        return self.batch_scores([obs])[0]


def _as_tensor(output):
    """``get_*_features`` return a tensor, or (newer transformers) an output with ``pooler_output``."""
    return output if hasattr(output, "shape") else output.pooler_output
