"""The cutter: a ball-end mill in its holder, as coaxial bodies along the tool axis.

Lengths are measured from the tool tip along the axis (tip to spindle), in millimetres:
    ball      a sphere of `ball_radius` whose lowest point is the tip
    flutes    a cylinder of the ball's radius up to `flute_length`
    shank     a cylinder of `shank_diameter` up to `stickout`, the length out of the holder
    holder    a cylinder of `holder_diameter` from `stickout` to `stickout + holder_length`
Without a holder (holder_diameter 0) the shank is taken as long as needed, the paper's model of a
long cutter: nothing of it may touch the part, however far up. With a holder, bodies end at the
holder's top, as CAM systems check them: choose a holder length that reaches the spindle nose.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass

from ..errors import InputError


@dataclass(frozen=True)
class Body:
    """One coaxial cylinder of the cutter: `radius`, from `start` to `end` along the axis, measured
    from the ball's centre (math.inf: unbounded)."""
    name: str
    radius: float
    start: float
    end: float


@dataclass(frozen=True)
class Cutter:
    """A ball-end mill in its holder (see the module doc); lengths in mm from the tip."""
    ball_radius: float = 2.0
    flute_length: float = 8.0
    shank_diameter: float = 4.0
    stickout: float = math.inf
    holder_diameter: float = 0.0
    holder_length: float = 0.0
    name: str = "ball end"

    def __post_init__(self):
        checks = [("ball radius", self.ball_radius), ("flute length", self.flute_length),
                  ("shank diameter", self.shank_diameter), ("stickout", self.stickout)]
        for label, value in checks:
            if not (value > 0):
                raise InputError(f"the cutter's {label} must be positive, got {value:g} mm",
                                 self.name, "give the ball-end mill's real dimensions")
        if self.flute_length < self.ball_radius:
            raise InputError(f"the flute length ({self.flute_length:g} mm) is shorter than the ball "
                             f"radius ({self.ball_radius:g} mm)", self.name,
                             "measure the flute length from the tip; it includes the ball")
        if self.holder_diameter < 0 or self.holder_length < 0:
            raise InputError("the holder's diameter and length cannot be negative", self.name,
                             "give 0 for no holder")
        if self.has_holder:
            if not math.isfinite(self.stickout):
                raise InputError("a holder needs a finite stickout (the tool length out of it)",
                                 self.name, "give the stickout in mm")
            if self.stickout < self.flute_length:
                raise InputError(f"the stickout ({self.stickout:g} mm) is shorter than the flutes "
                                 f"({self.flute_length:g} mm)", self.name,
                                 "the holder cannot grip the flutes; lengthen the stickout")
            if self.holder_length <= 0:
                raise InputError("a holder needs a positive length", self.name,
                                 "give the holder's length up to the spindle nose")

    @classmethod
    def ball_end(cls, diameter: float, flute_length: float | None = None, shank_diameter: float | None = None,
                 **sizes) -> "Cutter":
        """A ball end of `diameter`; unless given, its flutes are twice the diameter long and its
        shank is as wide as the ball (the one place this rule is written)."""
        if not (diameter > 0 and math.isfinite(diameter)):
            raise InputError(f"the cutter diameter must be positive, got {diameter:g} mm", None,
                             "give the ball-end mill's diameter, e.g. 4 mm")
        return cls(ball_radius=diameter / 2.0, flute_length=flute_length or 2.0 * diameter,
                   shank_diameter=shank_diameter or diameter, **sizes)

    @property
    def diameter(self) -> float:
        return 2.0 * self.ball_radius

    def with_allowance(self, allowance: float) -> "Cutter":
        """The cutter as the checks against the part see it while `allowance` of stock still
        stands on the part (after roughing): shank and holder wider by the allowance all round."""
        if not allowance > 0:
            return self
        return dataclasses.replace(self, shank_diameter=self.shank_diameter + 2.0 * allowance,
                                   holder_diameter=self.holder_diameter + 2.0 * allowance if self.has_holder else 0.0)

    @property
    def has_holder(self) -> bool:
        return self.holder_diameter > 0

    def bodies(self) -> list[Body]:
        """The cylinders above the ball's equator, measured from the ball's centre."""
        R = self.ball_radius
        # No holder: the shank is as long as needed, whatever the stickout (see the module doc).
        shank_end = self.stickout - R if self.has_holder else math.inf
        bodies = [Body("flutes", R, 0.0, self.flute_length - R),
                  Body("shank", self.shank_diameter / 2.0, self.flute_length - R, shank_end)]
        if self.has_holder:
            bodies.append(Body("holder", self.holder_diameter / 2.0, shank_end,
                               shank_end + self.holder_length))
        return [b for b in bodies if b.end > b.start]

    @property
    def reach(self) -> float:
        """Length from the ball's centre to the top of the last body (math.inf: unbounded)."""
        return max(b.end for b in self.bodies())

    def describe(self) -> str:
        text = f"{self.diameter:g} mm ball, flutes {self.flute_length:g} mm, shank {self.shank_diameter:g} mm"
        if self.has_holder:
            text += (f", stickout {self.stickout:g} mm, holder {self.holder_diameter:g} x "
                     f"{self.holder_length:g} mm")
        return text

    def as_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and math.isinf(v) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict) -> "Cutter":
        values = dict(data)
        if values.get("stickout") is None:
            values["stickout"] = math.inf
        return cls(**values)
