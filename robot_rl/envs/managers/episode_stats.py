"""Episode-end statistics gathered on the device with a mask, read out every few steps.

Masked resets run inside a captured CUDA graph, so they cannot build a Python dict of the
finished episodes' means each step (the number of finished episodes changes, and reading it would
need a host sync). Instead each step adds ``sum(value * done)`` and ``sum(done)`` into fixed
buffers; ``emit()`` turns them into means over every episode that ended since the last call.
"""

from __future__ import annotations

import torch


class EpisodeStats:
    def __init__(self, device: torch.device):
        self.device = device
        self.names: list[str] = []
        self.sums: torch.Tensor | None = None
        self.count = torch.zeros((), device=device)

    def add(self, mask: torch.Tensor, values: dict[str, torch.Tensor]) -> None:
        """Accumulate ``values`` (each ``[N]``) of the episodes where ``mask`` [N] is True."""
        if self.sums is None:  # first (eager) call fixes the layout before any graph capture
            self.names = list(values)
            self.sums = torch.zeros(len(self.names), device=self.device)
        # one [N, K] table and three kernels rather than two per value (this runs every step inside
        # the reset graph); where, not a product: a broken world's NaN times a zero weight is NaN
        table = torch.stack([values[k] if values[k].dtype == torch.float32 else values[k].float()
                             for k in self.names], dim=-1)
        self.sums += torch.where(mask[:, None], table, 0.0).sum(0)
        self.count += mask.float().sum()

    def emit(self) -> dict[str, torch.Tensor]:
        """Means since the last ``emit``; empty when no episode ended (one host read of the count,
        once per read-out, so that "no episode" is not logged as a success rate of 0)."""
        if self.sums is None or float(self.count) == 0.0:
            return {}
        means = self.sums / self.count.clamp_min(1.0)
        out = {name: means[i].clone() for i, name in enumerate(self.names)}
        out["Episode/count"] = self.count.clone()
        self.sums.zero_()
        self.count.zero_()
        return out
