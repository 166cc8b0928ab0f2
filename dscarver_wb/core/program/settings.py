"""What every program of a carve shares: feeds, spindle, the post-processor and the kinematics.

The defaults are the paper's machining setting (500 mm/min cutting feed) and the ones the
command line, the document objects and the panels all start from.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..choices import KINEMATICS, POSTS
from ..errors import InputError


@dataclass(frozen=True)
class ProgramSettings:
    """Feeds in mm/min (plunge: half the cutting feed unless given), spindle in rpm, a FreeCAD
    post-processor and the machine's kinematics (core.choices)."""
    feed: float = 500.0
    plunge_feed: float | None = None
    spindle: float = 12000.0
    post: str = "linuxcnc"
    kinematics: str = "xyzac-trt"

    def __post_init__(self):
        for name, value in (("feed", self.feed), ("spindle speed", self.spindle)):
            if not (value > 0 and value < float("inf")):
                raise InputError(f"the {name} must be a positive number, got {value:g}", None,
                                 "e.g. --feed 500 (mm/min), --spindle 12000 (rpm)")
        if self.plunge_feed is not None and not (0 < self.plunge_feed < float("inf")):
            raise InputError(f"the plunge feed must be a positive number, got {self.plunge_feed:g}", None,
                             "leave it unset for half the cutting feed")
        KINEMATICS.find(self.kinematics)
        POSTS.find(self.post)

    @property
    def plunge(self) -> float:
        return self.plunge_feed or self.feed / 2.0
