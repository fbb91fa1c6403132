"""Log-probabilities of label continuations under a language model, with the prompt run once.

Causal LMs: one forward pass over the prompt and the continuations' shared token tree.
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


def token_tree(continuations: list[list[int]]) -> dict[tuple[int, ...], int]:
    """Every proper prefix of every continuation, once, numbered so ancestors come first.

    These are the tokens the LM must read after the prompt: continuations that share words
    (" a", " an", " living" ...) share them, and a continuation's last token is never read.
    """
    nodes: dict[tuple[int, ...], int] = {}
    for tokens in continuations:
        for end in range(1, len(tokens)):
            nodes.setdefault(tuple(tokens[:end]), len(nodes))
    return nodes


def causal_continuation_logprobs(model, prompt_ids, continuations: list[list[int]]) -> np.ndarray:
    """sum_t log P(continuation_t | prompt, continuation_<t) for each continuation.

    One forward pass reads the prompt followed by the continuations' shared token tree: a 4D mask
    lets the prompt attend causally and each tree token attend to the prompt and its own
    ancestors. On a CPU a pass costs about as much as reading the weights once, so one pass over
    ~25 tokens beats a prompt pass plus a batched continuation pass.
    """
    import torch

    nodes = token_tree(continuations)
    keys = list(nodes)
    n_prompt, n = prompt_ids.shape[1], prompt_ids.shape[1] + len(keys)
    dtype = next(model.parameters()).dtype
    allowed = torch.zeros((n, n), dtype=torch.bool)
    allowed[:, :n_prompt] = torch.tril(torch.ones((n, n_prompt), dtype=torch.bool))
    for row, key in enumerate(keys):
        for end in range(1, len(key) + 1):
            allowed[n_prompt + row, n_prompt + nodes[key[:end]]] = True
    mask = torch.zeros((1, 1, n, n), dtype=dtype).masked_fill(~allowed, torch.finfo(dtype).min)
    positions = torch.tensor([list(range(n_prompt)) + [n_prompt + len(key) - 1 for key in keys]])
    sequence = torch.cat([prompt_ids, torch.tensor([[key[-1] for key in keys]], dtype=prompt_ids.dtype)], dim=1)
    with torch.inference_mode():
        logits = model(sequence, attention_mask=mask, position_ids=positions, use_cache=False,
                       logits_to_keep=len(keys) + 1).logits[0]
    logp = torch.log_softmax(logits.double(), dim=-1)   # row 0: after the prompt; row 1 + i: node i
    total = logp[0, [c[0] for c in continuations]].clone()
    for row, tokens in enumerate(continuations):
        for t in range(1, len(tokens)):
            total[row] += logp[1 + nodes[tuple(tokens[:t])], tokens[t]]
    return total.numpy()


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


def token_logprob_sums(logits, targets, mask):
    """Sum over positions of log P(targets[:, t] | logits[:, t]) where ``mask`` is 1: ``logits``
    (B, T, V) already aligned with ``targets`` (B, T) (the logits that predict each target)."""
    import torch

    logp = torch.log_softmax(logits.float(), dim=-1).gather(-1, targets.unsqueeze(-1)).squeeze(-1)
    return (logp * mask).sum(dim=-1)
