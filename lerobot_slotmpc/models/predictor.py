"""cOCVP: the action-conditioned object-centric transformer predictor (latent dynamics over slots)."""

import torch
from torch import Tensor, nn

from .blocks import KeyValueCache, TransformerLayer, sinusoidal_encoding
from .slot_metric import SlotChangeMetric

# Keys/values of every layer for all time steps seen so far, one cache per layer.
KVCache = list[KeyValueCache]


def cleared(cache: KVCache | None) -> KVCache | None:
    """`cache` emptied for a new rollout, its buffers kept (None stays None)."""
    for layer_cache in cache or ():
        layer_cache.clear()
    return cache


class ActionConditionedPredictor(nn.Module):
    """Predicts the next step's slots from all past slots and actions.

    Slots and the action of a step are projected into a shared token space and added; a sinusoidal code of
    the time step, the same for every slot of that step, is added too, so the model stays equivariant to
    permuting slots. Tokens of step t attend to all tokens of steps <= t (causal over time), which the
    key/value cache implements: each call of `step` feeds one time step. The output is a residual update
    of the current slots.
    """

    def __init__(
        self,
        *,
        slot_dim: int,
        action_dim: int,
        token_dim: int = 256,
        num_layers: int = 4,
        num_heads: int = 8,
        head_dim: int = 64,
        mlp_dim: int = 1024,
        zero_init_head: bool = False,
    ):
        super().__init__()
        self.token_dim = token_dim
        self.slot_proj = nn.Linear(slot_dim, token_dim)
        self.action_proj = nn.Linear(action_dim, token_dim)
        self.layers = nn.ModuleList(
            TransformerLayer(token_dim, num_heads, head_dim, mlp_dim) for _ in range(num_layers)
        )
        self.head = nn.Sequential(nn.LayerNorm(token_dim), nn.Linear(token_dim, slot_dim))
        if zero_init_head:  # the untrained model predicts slots held still
            nn.init.zeros_(self.head[-1].weight)
            nn.init.zeros_(self.head[-1].bias)
        # How the slots it learns to predict move; recorded in training, saved with the weights.
        self.change_metric = SlotChangeMetric(slot_dim)

    def new_cache(self) -> KVCache:
        """An empty key/value cache, one per layer."""
        return [KeyValueCache() for _ in self.layers]

    def step(self, slots: Tensor, action: Tensor, cache: KVCache | None = None) -> tuple[Tensor, KVCache]:
        """One step: slots (B, N, D) and action (B, A) at time t -> slots at t + 1 and `cache`, extended in
        place (a new one when None).

        The transformer runs in the dtype of its weights; the slots keep theirs (the residual update is
        added in the slots' dtype), so a reduced-precision copy can plan on float32 slots.
        """
        if cache is None:
            cache = self.new_cache()
        dtype = self.slot_proj.weight.dtype
        t = cache[0].length // slots.shape[1]
        time_code = sinusoidal_encoding(torch.tensor(t, device=slots.device), self.token_dim).to(dtype)
        x = self.slot_proj(slots.to(dtype)) + self.action_proj(action.to(dtype))[:, None] + time_code
        for layer, layer_cache in zip(self.layers, cache, strict=True):
            x = layer(x, layer_cache)
        return slots + self.head(x).to(slots.dtype), cache

    def rollout(self, slots: Tensor, actions: Tensor, cache: KVCache | None = None) -> Tensor:
        """Autoregressive rollout from seed slots (B, N, D) under actions (B, H, A) -> slots (B, H, N, D).

        A `cache` from an earlier rollout lends its buffers: it is cleared first.
        """
        predictions, cache = [], cleared(cache)
        for t in range(actions.shape[1]):
            slots, cache = self.step(slots, actions[:, t], cache)
            predictions.append(slots)
        return torch.stack(predictions, dim=1)
