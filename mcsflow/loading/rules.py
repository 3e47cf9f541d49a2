"""Engine-agnostic bookkeeping of a compression test: stop rule and monitoring points.

Both act on the sampled (strain, stress) path of the test; stress compression positive [Pa],
strain shortening positive [1].
"""

from __future__ import annotations

from dataclasses import dataclass, field

MONITOR_LABELS: tuple[str, ...] = ("A", "B", "C", "D", "E", "F", "G", "H")


@dataclass(slots=True)
class StopRule:
    """Stop after the peak once stress < ``fraction`` × peak, or at ``strain_limit``.

    The peak is the largest stress seen so far; the first sample after it whose stress is below
    ``fraction * peak`` fires the rule, but only once the strain has reached ``min_strain``: the
    platen start sends a stress wave through the specimen whose first maximum (and the dip after
    it) would otherwise count as peak and failure on a large specimen. ``update`` returns the
    reason to stop (``"post_peak"`` or ``"strain_limit"``) or ``None``; the state is plain
    numbers so it checkpoints trivially.
    """

    fraction: float
    strain_limit: float
    min_strain: float = 0.0
    peak_stress: float = 0.0
    peak_strain: float = 0.0
    peak_step: int = -1
    reason: str | None = None

    def update(self, step: int, strain: float, stress: float) -> str | None:
        """Feed one sample; return the stop reason once it fires (sticky)."""
        if self.reason is not None:
            return self.reason
        if stress > self.peak_stress:
            self.peak_stress, self.peak_strain, self.peak_step = stress, strain, step
        elif (
            strain >= self.min_strain
            and self.peak_stress > 0.0
            and stress < self.fraction * self.peak_stress
        ):
            self.reason = "post_peak"
        if self.reason is None and strain >= self.strain_limit:
            self.reason = "strain_limit"
        return self.reason


@dataclass(slots=True)
class MonitoringPoints:
    """Monitoring strains (paper A-E: 1.0, 2.0, 3.0, 3.4, 3.6 per mille) crossed by the test.

    ``due(strain)`` returns the labels of all points whose strain has been reached since the
    last call, in order, each once.
    """

    strains: tuple[float, ...]
    labels: tuple[str, ...] = ()
    _next: int = field(default=0, repr=False)

    def __post_init__(self) -> None:
        if not self.labels:
            if len(self.strains) > len(MONITOR_LABELS):
                raise ValueError(f"at most {len(MONITOR_LABELS)} monitoring strains")
            self.labels = MONITOR_LABELS[: len(self.strains)]
        if len(self.labels) != len(self.strains):
            raise ValueError("one label per monitoring strain")

    def due(self, strain: float) -> list[str]:
        """Labels of the points reached at this strain (not returned before)."""
        out: list[str] = []
        while self._next < len(self.strains) and strain >= self.strains[self._next]:
            out.append(self.labels[self._next])
            self._next += 1
        return out

    def strain_of(self, label: str) -> float:
        """Monitoring strain of a label [1]."""
        return self.strains[self.labels.index(label)]

    @property
    def done(self) -> int:
        """How many points have been reached (checkpointed so a resume does not repeat them)."""
        return self._next

    def restore(self, done: int) -> None:
        """Restore the progress saved by :attr:`done`."""
        self._next = int(done)
