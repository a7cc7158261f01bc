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


def combine(mean: Tensor, spread: Tensor, batch_mean: Tensor, batch_spread: Tensor, batches: int, outer):
    """Update running `mean` and `spread` (a covariance, or variances) in place with the `batches`-th batch's
    own, every batch weighing alike; `outer(shift, shift)` is the spread of the batch means' shift."""
    shift = batch_mean - mean
    spread += (batch_spread - spread) / batches + (batches - 1) / batches**2 * outer(shift, shift)
    mean += shift / batches


class SlotWhitening(nn.Module):
    """Slots minus their running mean, in units of their running covariance (pooled over slots).

    Every observed batch weighs alike; the covariance is combined from each batch's own centred covariance
    and mean, so that directions of small variance around a large mean keep their precision. The whitening
    is kept up to date as a buffer, so applying it is one matrix product (nothing data-dependent inside a
    compiled planning pass); before any batch it is the identity.
    """

    def __init__(self, slot_dim: int, eps: float):
        super().__init__()
        self.eps = eps
        self.register_buffer("mean", torch.zeros(slot_dim))
        self.register_buffer("covariance", torch.zeros(slot_dim, slot_dim))
        self.register_buffer("batches", torch.zeros((), dtype=torch.long))
        self.register_buffer("matrix", torch.eye(slot_dim))

    @property
    def measured(self) -> bool:
        return bool(self.batches > 0)

    @torch.no_grad()
    def observe(self, slots: Tensor) -> None:
        """Add one batch of slots (..., D)."""
        x = slots.reshape(-1, slots.shape[-1]).float()
        if not len(x):
            return
        self.batches += 1
        centred = x - x.mean(0)
        combine(
            self.mean,
            self.covariance,
            x.mean(0),
            centred.T @ centred / len(x),
            self.batches.item(),
            torch.outer,
        )
        self.matrix.copy_(whitening_matrix(self.covariance, self.eps))

    def forward(self, slots: Tensor) -> Tensor:
        return (slots - self.mean.to(slots.dtype)) @ self.matrix.to(slots.dtype)


class SlotStandardization(nn.Module):
    """Each slot index's values minus their running mean, over their running standard deviation.

    With learned slot initialisations SAVi keeps each kind of object in the same slot from episode to
    episode, so a slot's own statistics bring out what varies within it (a small object's position) that
    the differences between slots would swamp in pooled ones. `eps` times the mean variance is added to
    every variance. Kept up to date as a buffer, as SlotWhitening; before any batch it is the identity.
    """

    def __init__(self, num_slots: int, slot_dim: int, eps: float):
        super().__init__()
        self.eps = eps
        self.register_buffer("mean", torch.zeros(num_slots, slot_dim))
        self.register_buffer("variance", torch.zeros(num_slots, slot_dim))
        self.register_buffer("batches", torch.zeros((), dtype=torch.long))
        self.register_buffer("scale", torch.ones(num_slots, slot_dim))

    @property
    def measured(self) -> bool:
        return bool(self.batches > 0)

    @torch.no_grad()
    def observe(self, slots: Tensor) -> None:
        """Add one batch of slots (..., N, D)."""
        x = slots.reshape(-1, *slots.shape[-2:]).float()
        if not len(x):
            return
        self.batches += 1
        batch_mean = x.mean(0)
        combine(
            self.mean,
            self.variance,
            batch_mean,
            (x - batch_mean).pow(2).mean(0),
            self.batches.item(),
            torch.mul,
        )
        self.scale.copy_((self.variance + self.eps * self.variance.mean()).rsqrt())

    def forward(self, slots: Tensor) -> Tensor:
        return (slots - self.mean.to(slots.dtype)) * self.scale.to(slots.dtype)
