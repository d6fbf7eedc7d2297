"""The paper's adaptive curriculum on the probability p of a hard case.

p starts at 0.01. After each training iteration, the success rate over the most recent
`window` finished training episodes (all of them, hard or not; success = a bridge stands at
the episode's last step) is compared with two thresholds: above 0.6, p rises by 0.1; below
0.3, it falls by 0.1; p stays in [0.01, 1]. Until `window` episodes have finished, the rate is
over those there are. "Without curriculum" is a fixed p = 0.91.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

NO_CURRICULUM_P = 0.91  # the paper's "without curriculum": hard cases with fixed probability


@dataclass(frozen=True)
class CurriculumConfig:
    initial: float = 0.01
    step: float = 0.1
    raise_above: float = 0.6
    lower_below: float = 0.3
    minimum: float = 0.01
    maximum: float = 1.0
    window: int = 100
    fixed: float | None = None  # a fixed p, no adaptation ("w/o CL": NO_CURRICULUM_P)

    def __post_init__(self) -> None:
        for name in ("initial", "minimum", "maximum"):
            value = getattr(self, name)
            if not 0 <= value <= 1:
                raise ValueError(f"curriculum {name} must be in [0, 1], got {value}")
        if self.fixed is not None and not 0 <= self.fixed <= 1:
            raise ValueError(f"curriculum fixed p must be in [0, 1], got {self.fixed}")
        if self.window < 1:
            raise ValueError(f"curriculum window must be >= 1, got {self.window}")


class AdaptiveCurriculum:
    def __init__(self, config: CurriculumConfig | None = None):
        self.config = config if config is not None else CurriculumConfig()
        self.p = self.config.fixed if self.config.fixed is not None else self.config.initial
        self.recent: deque[bool] = deque(maxlen=self.config.window)

    def record(self, successes) -> None:
        self.recent.extend(bool(s) for s in successes)

    @property
    def success_rate(self) -> float | None:
        return sum(self.recent) / len(self.recent) if self.recent else None

    def update(self) -> float:
        """Called once after each iteration; returns the new p."""
        rate, c = self.success_rate, self.config
        if c.fixed is None and rate is not None:
            if rate > c.raise_above:
                self.p = min(self.p + c.step, c.maximum)
            elif rate < c.lower_below:
                self.p = max(self.p - c.step, c.minimum)
            self.p = round(self.p, 10)  # keep 0.01 + 0.1 + ... free of float drift
        return self.p

    def state_dict(self) -> dict:
        return {"p": self.p, "recent": list(self.recent)}

    def load_state_dict(self, state: dict) -> None:
        # Within this curriculum's bounds, or its fixed p: a branched run may have lowered
        # the ceiling or fixed p.
        self.p = (self.config.fixed if self.config.fixed is not None else
                  min(max(float(state["p"]), self.config.minimum), self.config.maximum))
        self.recent = deque((bool(s) for s in state["recent"]), maxlen=self.config.window)
