"""Support phases: the shared result type of support detection, synth ground truth and S4D.

Phases are half-open frame intervals ``[start, end)``, 0-based, per foot ``LF RF LH RH``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.errors import ValidationError


def phases_from_mask(mask) -> np.ndarray:
    """Runs of True in a boolean ``(F,)`` mask as ``(K, 2)`` int ``[start, end)`` pairs."""
    m = np.asarray(mask, dtype=bool).astype(np.int8)
    d = np.diff(np.concatenate(([0], m, [0])))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return np.stack([starts, ends], axis=1).astype(np.int64) if starts.size else np.zeros((0, 2), np.int64)


def mask_from_phases(phases, n_frames: int) -> np.ndarray:
    """Boolean ``(n_frames,)`` mask, True inside the ``[start, end)`` phases."""
    d = np.zeros(n_frames + 1, dtype=np.int64)
    p = np.asarray(phases, dtype=np.int64).reshape(-1, 2)
    if p.size:
        np.add.at(d, np.clip(p[:, 0], 0, n_frames), 1)
        np.add.at(d, np.clip(p[:, 1], 0, n_frames), -1)
    return np.cumsum(d[:-1]) > 0


@dataclass(frozen=True)
class SupportPhases:
    """Per-foot support (contact) over a motion.

    Attributes
    ----------
    contact : ndarray of bool, shape (F, 4)
        Columns in ``FEET`` order ``LF RF LH RH``.
    fps : float
    ground_height : float
        Metres, Y up (the ground the heights were measured from).
    thresholds : dict
        Everything used to decide: at least ``height`` (m), ``speed`` (m/s), ``auto`` (bool).
    """

    contact: np.ndarray
    fps: float
    ground_height: float = 0.0
    thresholds: dict = field(default_factory=dict)

    def __post_init__(self):
        c = np.asarray(self.contact, dtype=bool)
        if c.ndim != 2 or c.shape[1] != 4:
            raise ValidationError(f"contact: expected shape (n_frames, 4), got {c.shape}")
        object.__setattr__(self, "contact", c)

    @property
    def n_frames(self) -> int:
        return int(self.contact.shape[0])

    def phases(self, foot: str) -> np.ndarray:
        """``(K, 2)`` ``[start, end)`` support phases of ``foot``."""
        return phases_from_mask(self.contact[:, FEET.index(foot)])

    def duty_factor(self, foot: str) -> float:
        """Fraction of frames in support."""
        return float(self.contact[:, FEET.index(foot)].mean()) if self.n_frames else 0.0

    def feet_dict(self) -> dict:
        """``{foot: {"phases": [[start, end], ...], "duty_factor": x}}`` (the shape of docs/cli.md),
        plus ``"sliding": [[start, end, speed], ...]`` when the thresholds record sliding
        supports (``thresholds["sliding"]``, :mod:`mkmquad.analysis.slides`)."""
        out = {f: {"phases": self.phases(f).tolist(), "duty_factor": self.duty_factor(f)} for f in FEET}
        sliding = (self.thresholds or {}).get("sliding")
        if isinstance(sliding, dict):
            for f in FEET:
                out[f]["sliding"] = [list(x) for x in (sliding.get("feet") or {}).get(f, [])]
        return out

    @classmethod
    def from_phases(cls, feet: dict, n_frames: int, fps: float, **kw) -> "SupportPhases":
        """From ``{foot: [[start, end], ...]}`` or the ``feet_dict`` shape."""
        cols = []
        for f in FEET:
            ph = feet[f]["phases"] if isinstance(feet[f], dict) else feet[f]
            cols.append(mask_from_phases(ph, n_frames))
        return cls(np.stack(cols, axis=1) if cols else np.zeros((n_frames, 4), bool), fps, **kw)
