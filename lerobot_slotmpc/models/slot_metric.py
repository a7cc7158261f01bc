"""Slot space in units of what training saw: differences whitened by the second moment of the slot changes
seen in training (so that directions in which slots rarely change weigh as much as the few in which they
change a lot), and slots normalised by their own statistics (pooled and whitened, or per slot index)."""

import torch
from torch import Tensor, nn

SLOT_METRICS = ("euclidean", "whitened")
INPUT_NORMALIZATIONS = ("none", "whitened", "per_slot")


def whitening_matrix(moment: Tensor, eps: float) -> Tensor:
    """The matrix W (D, D) for which x @ W is x in units of the second moment `moment` (D, D). `eps` times
    the mean eigenvalue is added to every eigenvalue, so directions never seen to vary stay bounded."""
    values, vectors = torch.linalg.eigh(moment.float())
    scale = (values.clamp_min(0) + eps * values.clamp_min(0).mean()).rsqrt()
    return (vectors * scale) @ vectors.T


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
        if not self.measured:
            raise RuntimeError(
                "This cOCVP has no statistics of slot changes (trained before they were recorded, or not yet "
                "trained): train the dynamics stage again, or use the euclidean slot metric."
            )
        return whitening_matrix(self.second_moment, eps)


class RunningSlotStatistics(nn.Module):
    """Running mean and spread of slots over training batches, every batch weighing alike. Each batch's own
    centred spread is combined with the spread of the batch means, so that small variances around a large
    mean keep their precision. Subclasses define the spread (`_spread` of centred rows) and the transform,
    which they keep up to date as buffers (`_refresh`): applying it is nothing data-dependent, even inside a
    compiled planning pass, and before any batch it is the identity."""

    def __init__(self, mean_shape: tuple[int, ...], spread_shape: tuple[int, ...], eps: float):
        super().__init__()
        self.eps = eps
        self.register_buffer("mean", torch.zeros(mean_shape))
        self.register_buffer("spread", torch.zeros(spread_shape))
        self.register_buffer("batches", torch.zeros((), dtype=torch.long))

    @property
    def measured(self) -> bool:
        return bool(self.batches > 0)

    @torch.no_grad()
    def observe(self, slots: Tensor) -> None:
        """Add one batch of slots (..., *mean_shape)."""
        x = slots.reshape(-1, *self.mean.shape).float()
        if not len(x):
            return
        self.batches += 1
        n, batch_mean = self.batches.item(), x.mean(0)
        shift = batch_mean - self.mean
        self.spread += (self._spread(x - batch_mean) - self.spread) / n
        self.spread += (n - 1) / n**2 * self._spread(shift[None])
        self.mean += shift / n
        self._refresh()

    def _spread(self, centred: Tensor) -> Tensor:
        raise NotImplementedError

    def _refresh(self) -> None:
        raise NotImplementedError


class SlotWhitening(RunningSlotStatistics):
    """Slots minus their running mean, in units of their running covariance (`spread`, D x D), pooled over
    slots."""

    def __init__(self, slot_dim: int, eps: float):
        super().__init__((slot_dim,), (slot_dim, slot_dim), eps)
        self.register_buffer("matrix", torch.eye(slot_dim))

    def _spread(self, centred: Tensor) -> Tensor:
        return centred.T @ centred / len(centred)

    def _refresh(self) -> None:
        self.matrix.copy_(whitening_matrix(self.spread, self.eps))

    def forward(self, slots: Tensor) -> Tensor:
        return (slots - self.mean.to(slots.dtype)) @ self.matrix.to(slots.dtype)


class SlotStandardization(RunningSlotStatistics):
    """Each slot index's values minus their running mean, over their running standard deviation (`spread`:
    the variances, N x D).

    With learned slot initialisations SAVi keeps each kind of object in the same slot from episode to
    episode, so a slot's own statistics bring out what varies within it (a small object's position) that
    the differences between slots would swamp in pooled ones. `eps` times the mean variance is added to
    every variance.
    """

    def __init__(self, num_slots: int, slot_dim: int, eps: float):
        super().__init__((num_slots, slot_dim), (num_slots, slot_dim), eps)
        self.register_buffer("scale", torch.ones(num_slots, slot_dim))

    def _spread(self, centred: Tensor) -> Tensor:
        return centred.pow(2).mean(0)

    def _refresh(self) -> None:
        self.scale.copy_((self.spread + self.eps * self.spread.mean()).rsqrt())

    def forward(self, slots: Tensor) -> Tensor:
        return (slots - self.mean.to(slots.dtype)) * self.scale.to(slots.dtype)
