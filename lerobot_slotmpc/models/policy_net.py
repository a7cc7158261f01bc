"""The policy prior: a transformer over one step's slots plus a learnable [ACT] token."""

import torch
from torch import Tensor, nn

from .blocks import TransformerEncoder


class SlotPolicy(nn.Module):
    """Regresses an action from the slots of one time step.

    The slots and a learned [ACT] token attend to each other; the [ACT] token's output is mapped to the
    action. No positional code is used, so the action does not depend on the order of the slots. An
    `input_normalization` module (slot_metric's SlotWhitening or SlotStandardization, whose statistics the
    training loop observes) maps the slots first. A `goal_conditioned` prior also reads the goal's slots,
    normalised alike, as more tokens marked by a learned goal embedding.
    """

    def __init__(
        self,
        *,
        slot_dim: int,
        action_dim: int,
        token_dim: int = 256,
        num_layers: int = 4,
        num_heads: int = 4,
        head_dim: int = 64,
        mlp_dim: int = 1024,
        input_normalization: nn.Module | None = None,
        goal_conditioned: bool = False,
    ):
        super().__init__()
        self.input_normalization = input_normalization
        self.act_token = nn.Parameter(torch.zeros(token_dim))
        self.goal_token = nn.Parameter(torch.zeros(token_dim)) if goal_conditioned else None
        self.slot_proj = nn.Sequential(nn.LayerNorm(slot_dim), nn.Linear(slot_dim, token_dim))
        self.transformer = TransformerEncoder(token_dim, num_layers, num_heads, head_dim, mlp_dim)
        self.head = nn.Sequential(nn.LayerNorm(token_dim), nn.Linear(token_dim, action_dim))

    @property
    def goal_conditioned(self) -> bool:
        return self.goal_token is not None

    def forward(self, slots: Tensor, goal_slots: Tensor | None = None) -> Tensor:
        """Slots (..., N, D), and for a goal-conditioned prior the goal's slots of the same shape -> action
        (..., A), in the slots' dtype (computed in the weights' dtype). Other priors ignore `goal_slots`."""
        tokens = self._tokens(slots)
        if self.goal_conditioned:
            if goal_slots is None:
                raise ValueError("This prior is goal-conditioned: pass the goal's slots as well.")
            tokens = torch.cat([tokens, self._tokens(goal_slots) + self.goal_token], dim=1)
        act = self.act_token.expand(tokens.shape[0], 1, -1)
        out = self.transformer(torch.cat([act, tokens], dim=1))[:, 0]
        return self.head(out).view(*slots.shape[:-2], -1).to(slots.dtype)

    def _tokens(self, slots: Tensor) -> Tensor:
        """Slots (..., N, D) -> tokens (M, N, token_dim), M the product of the leading dims."""
        if self.input_normalization is not None:
            slots = self.input_normalization(slots)
        return self.slot_proj(slots.reshape(-1, *slots.shape[-2:]).to(self.act_token.dtype))
