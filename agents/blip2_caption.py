"""Zero-shot BLIP-2 captioning, as the paper uses it: for each view, every caption "This room is
a(n) {room}." is scored by the language model's log-probability of the label words after the
image's query tokens and the prompt (optionally after the room's objects). Decoder-only language
models (BLIP-2 OPT) are supported. Weights: a local path or hub id (e.g. a download of
Salesforce/blip2-opt-2.7b); none ships in a registry package reachable here."""

from __future__ import annotations

import numpy as np

from agents import language
from agents.base import Agent, log_softmax
from agents.lm_scoring import token_logprob_sums
from agents.models import load_vision_language_model
from roomenv import options
from roomenv.errors import ConfigError

PROMPT = "This room is"


class Blip2CaptionAgent(Agent):
    name = "blip2-caption"
    needs = ("rgb",)
    transient = ("_model",)

    def __init__(self, *args, model: str | None = None, prompt: str = PROMPT, objects: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.model_name, self.prompt_text = model, str(prompt)
        self.use_objects = options.boolean("objects", objects)
        if self.use_objects:
            self.needs = ("rgb", "objects")
        self._model = None

    def model(self):
        if self._model is None:
            self._model = load_vision_language_model(self.model_name, "Blip2ForConditionalGeneration", self.name)
            if not self._model[2].config.use_decoder_only_language_model:
                raise ConfigError(f"{self.name}: {self.model_name!r} has an encoder-decoder language model; "
                                  "only decoder-only BLIP-2 models (OPT) are supported")
        return self._model

    def prefix(self, obs) -> str:
        if not self.use_objects:
            return self.prompt_text
        names = self.object_names(obs)
        listed = language.join([language.article(n) for n in names]) if names else "nothing we know"
        return f"This room contains {listed}. {self.prompt_text}"

    def batch_scores(self, observations) -> np.ndarray:
        import torch

        tokenizer, processor, network = self.model()
        pixels = processor(images=[np.asarray(i) for i in self.images(observations, "rgb")], return_tensors="pt")["pixel_values"]
        answers = [tokenizer(" " + language.article(r) + ".", add_special_tokens=False)["input_ids"]
                   for r in self.room_labels]
        rows = []
        with torch.inference_mode():
            queries = network.get_image_features(pixel_values=pixels, return_dict=True).pooler_output
            for view, obs in enumerate(observations):
                prefix = tokenizer(self.prefix(obs))["input_ids"]
                ids, targets = [], []
                length = max(len(prefix) + len(a) for a in answers)
                for answer in answers:
                    sequence = prefix + answer
                    pad = length - len(sequence)
                    ids.append(sequence + [tokenizer.pad_token_id or 0] * pad)
                    targets.append([0] * len(prefix) + [1] * len(answer) + [0] * pad)
                ids, targets = torch.tensor(ids), torch.tensor(targets, dtype=torch.float32)
                text = network.get_input_embeddings()(ids)
                image = queries[view:view + 1].to(text.dtype).expand(len(answers), -1, -1)
                embeds = torch.cat([image, text], dim=1)   # padding comes last: causal attention ignores it
                logits = network.language_model(inputs_embeds=embeds).logits
                q = image.shape[1]      # logits at q + j predict text token j + 1
                sums = token_logprob_sums(logits[:, q:-1], ids[:, 1:], targets[:, 1:])
                rows.append(log_softmax(sums.float().numpy()))
        return np.stack(rows)

    def scores(self, obs) -> np.ndarray:
        return self.batch_scores([obs])[0]
