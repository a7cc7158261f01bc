"""A metric on slot space in units of how slots move: differences whitened by the second moment of the slot
changes seen in training, so that directions in which slots rarely change weigh as much as the few in
which they change a lot."""

import torch
from torch import Tensor, nn

SLOT_METRICS = ("euclidean", "whitened")


class SlotChangeMetric(nn.Module):
    """Running second moment of slot changes (pooled over slots and steps) and the whitening it defines."""

    def __init__(self, slot_dim: int):
        super().__init__()
        self.register_buffer("second_moment", torch.zeros(slot_dim, slot_dim))
        self.register_buffer("batches", torch.zeros((), dtype=torch.long))

    @property
    def measured(self) -> bool:
        return bool(self.batches > 0)

    @torch.no_grad()
    def observe(self, changes: Tensor) -> None:
        """Add one batch of slot changes (..., D) to the running mean of their second moment."""
        x = changes.reshape(-1, changes.shape[-1]).float()
        if not len(x):
            return
        self.batches += 1
        self.second_moment += (x.T @ x / len(x) - self.second_moment) / self.batches

    def whitening(self, eps: float) -> Tensor:
        """The matrix W (D, D) for which x @ W is x in units of the observed changes. `eps` times the mean
        eigenvalue is added to every eigenvalue, so directions in which slots never changed stay bounded."""
        if not self.measured:
            raise RuntimeError(
                "This cOCVP has no statistics of slot changes (trained before they were recorded, or not yet "
                "trained): train the dynamics stage again, or use the euclidean slot metric."
            )
        values, vectors = torch.linalg.eigh(self.second_moment.float())
        scale = (values.clamp_min(0) + eps * values.clamp_min(0).mean()).rsqrt()
        return (vectors * scale) @ vectors.T
