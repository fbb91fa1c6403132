"""BLIP visual question answering, as the paper uses it: each view is asked "What type of room is
this?" (optionally after the room's object labels: "This room contains a bed, a lamp and a
desk. ...") and every room label is scored as the answer by the answer decoder's log-probability
(scoring, not generation, keeps answers in the label set). Zero-shot by default; ``epochs > 0``
fine-tunes on the training views with the answer's language-model loss (the paper: AdamW lr 5e-6,
weight decay 0.01, 5 epochs, batch 8). Weights: a local path or hub id (e.g. a download of
Salesforce/blip-vqa-base); none ships in a registry package reachable here."""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from agents import language
from agents.base import Agent, log_softmax
from agents.lm_scoring import token_logprob_sums
from agents.models import load_vision_language_model
from roomenv import options

QUESTION = "What type of room is this?"


class BlipVQAAgent(Agent):
    name = "blip-vqa"
    needs = ("rgb",)
    trains_on = "views"
    transient = ("_model",)

    def __init__(self, *args, model: str | None = None, question: str = QUESTION, objects: bool = False,
                 k: int | None = None, epochs: int = 0, lr: float = 5e-6, weight_decay: float = 0.01,
                 batch_size: int = 8, progress: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self.model_name, self.question = model, str(question)
        self.use_objects = options.boolean("objects", objects)
        self.k = None if k is None else options.integer("k", k, 1)
        self.epochs = options.integer("epochs", epochs, 0)
        self.lr, self.weight_decay = options.number("lr", lr, 0.0), options.number("weight_decay", weight_decay, 0.0)
        self.batch_size = options.integer("batch_size", batch_size, 1)
        self.progress = options.boolean("progress", progress)
        self.trainable = self.epochs > 0
        if self.use_objects:
            self.needs = ("rgb", "objects")
        self._model = None
        self._tuned = None   # fine-tuned weights (a state dict), kept when the agent is saved

    def model(self):
        if self._model is None:
            self._model = load_vision_language_model(self.model_name, "BlipForQuestionAnswering", self.name)
            if self._tuned is not None:
                self._model[2].load_state_dict(self._tuned)
        return self._model

    def prompt(self, obs) -> str:
        if not self.use_objects:
            return self.question
        names = self.object_names(obs)[: self.k] if self.k else self.object_names(obs)
        listed = language.join([language.article(n) for n in names]) if names else "nothing we know"
        return f"This room contains {listed}. {self.question}"

    def _answers(self):
        """Answer token ids (B labels, T) starting with the decoder's start token, and their mask."""
        tokenizer, _, network = self.model()
        tokens = tokenizer(list(self.room_labels), padding=True, return_tensors="pt")
        ids = tokens["input_ids"].clone()
        ids[:, 0] = network.decoder_start_token_id
        return ids, tokens["attention_mask"]

    def _question_states(self, observations):
        import torch

        tokenizer, processor, network = self.model()
        pixels = processor(images=[np.asarray(i) for i in self.images(observations, "rgb")], return_tensors="pt")["pixel_values"]
        text = tokenizer([self.prompt(o) for o in observations], padding=True, return_tensors="pt")
        image = network.vision_model(pixel_values=pixels).last_hidden_state
        states = network.text_encoder(input_ids=text["input_ids"], attention_mask=text["attention_mask"],
                                      encoder_hidden_states=image,
                                      encoder_attention_mask=torch.ones(image.shape[:-1], dtype=torch.long))[0]
        return states, text["attention_mask"]

    def _label_logprobs(self, observations, labels=None):
        """log P(answer = label | view, question) as a torch tensor: (views, labels) for every
        label, or (views,) for one label index per view (``labels``, for training)."""
        _, _, network = self.model()
        states, question_mask = self._question_states(observations)
        ids, mask = self._answers()
        n_views = len(observations)
        if labels is not None:
            ids, mask = ids[list(labels)], mask[list(labels)]
        else:
            n_labels = len(self.room_labels)
            states = states.repeat_interleave(n_labels, dim=0)
            question_mask = question_mask.repeat_interleave(n_labels, dim=0)
            ids, mask = ids.repeat(n_views, 1), mask.repeat(n_views, 1)
        logits = network.text_decoder(input_ids=ids, attention_mask=mask, encoder_hidden_states=states,
                                      encoder_attention_mask=question_mask, return_dict=True).logits
        sums = token_logprob_sums(logits[:, :-1], ids[:, 1:], mask[:, 1:])
        return sums if labels is not None else sums.view(n_views, len(self.room_labels))

    def batch_scores(self, observations) -> np.ndarray:
        import torch

        self.model()   # loaded outside inference mode, so its weights stay trainable
        with torch.inference_mode():
            scores = self._label_logprobs(observations).float().numpy()
        return np.stack([log_softmax(row) for row in scores])

    def scores(self, obs) -> np.ndarray:
        return self.batch_scores([obs])[0]

    def fit(self, examples):
        """Fine-tune on training views: maximise log P(true label | view, question)."""
        import torch

        if self.epochs == 0:
            return self
        torch.manual_seed(self.seed)
        _, _, network = self.model()
        optimiser = torch.optim.AdamW(network.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        network.train()
        for _ in tqdm(range(self.epochs), desc=f"{self.name} fine-tuning", disable=not self.progress):
            batch = []
            for item in [*examples, None]:
                if item is not None:
                    batch.append(item)
                if batch and (len(batch) == self.batch_size or item is None):
                    loss = -self._label_logprobs([obs for obs, _ in batch], [label for _, label in batch]).mean()
                    optimiser.zero_grad()
                    loss.backward()
                    optimiser.step()
                    batch = []
        network.eval()
        self._tuned = {k: v.detach().clone() for k, v in network.state_dict().items()}
        return self
