"""Log-probabilities of label continuations under a language model, with the prompt run once.

Causal LMs: the prompt runs once and its KV cache is repeated for a batch of all continuations.
Encoder-decoder LMs (T5): the encoder runs once; the decoder scores every label as its target.
"""

from __future__ import annotations

import numpy as np


def pad_batch(continuations: list[list[int]], pad: int):
    import torch

    width = max(len(c) for c in continuations)
    batch = torch.full((len(continuations), width), pad, dtype=torch.long)
    mask = torch.zeros((len(continuations), width), dtype=torch.long)
    for row, tokens in enumerate(continuations):
        batch[row, : len(tokens)] = torch.tensor(tokens)
        mask[row, : len(tokens)] = 1
    return batch, mask


def _cache_kwarg(model) -> str:
    """transformers >= 5.x names the KV cache argument ``cache`` (``past_key_values`` before)."""
    import inspect

    return "cache" if "cache" in inspect.signature(model.forward).parameters else "past_key_values"


def _returned_cache(output):
    cache = getattr(output, "cache", None)
    return cache if cache is not None else output.past_key_values


def causal_continuation_logprobs(model, prompt_ids, continuations: list[list[int]]) -> np.ndarray:
    """sum_t log P(continuation_t | prompt, continuation_<t) for each continuation."""
    import torch

    batch, mask = pad_batch(continuations, 0)
    with torch.inference_mode():
        out = model(prompt_ids, use_cache=True, logits_to_keep=1)
        first = torch.log_softmax(out.logits[0, -1], dim=-1)[batch[:, 0]]
        total = first
        if batch.shape[1] > 1:
            cache = _returned_cache(out)
            cache.batch_repeat_interleave(len(continuations))
            context = torch.ones((len(continuations), prompt_ids.shape[1]), dtype=torch.long)
            attention = torch.cat([context, mask[:, :-1]], dim=1)
            logits = model(batch[:, :-1], attention_mask=attention, use_cache=True,
                           **{_cache_kwarg(model): cache}).logits
            rest = torch.log_softmax(logits, dim=-1).gather(2, batch[:, 1:, None])[..., 0]
            total = total + (rest * mask[:, 1:]).sum(dim=1)
    return total.double().numpy()


def seq2seq_continuation_logprobs(model, prompt_ids, continuations: list[list[int]]) -> np.ndarray:
    """sum_t log P(label_t | encoder(prompt), label_<t) for each label (T5 and similar)."""
    import torch
    from transformers.modeling_outputs import BaseModelOutput

    batch, mask = pad_batch(continuations, 0)
    labels = batch.masked_fill(mask == 0, -100)
    with torch.inference_mode():
        encoded = model.get_encoder()(input_ids=prompt_ids).last_hidden_state
        encoded = encoded.expand(len(continuations), -1, -1)
        logits = model(encoder_outputs=BaseModelOutput(last_hidden_state=encoded), labels=labels).logits
        logp = torch.log_softmax(logits, dim=-1).gather(2, batch[:, :, None])[..., 0]
    return (logp * mask).sum(dim=1).double().numpy()


def continuation_logprobs(model, prompt_ids, continuations) -> np.ndarray:
    if getattr(model.config, "is_encoder_decoder", False):
        return seq2seq_continuation_logprobs(model, prompt_ids, continuations)
    return causal_continuation_logprobs(model, prompt_ids, continuations)
