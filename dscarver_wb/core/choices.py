"""Every choice DSCarver offers, under every name it goes by: one table per choice.

A choice has a key (the core's word and the command line's: "fermat"), the value of the FreeCAD
enumeration property that holds it ("FermatSpiral"), the label the GUI shows ("Fermat spiral")
and, where tables need one, a letter ("F", the paper's Table 2 columns). The core settings
validate keys against these tables, the document objects list their enumerations from them, the
command line offers their keys and the panels their labels, so no name is written twice.
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import InputError


@dataclass(frozen=True)
class Choice:
    """One value of a choice, by all its names."""
    key: str            # core and command line
    prop: str           # FreeCAD enumeration value
    label: str          # GUI text
    letter: str = ""    # column letter of comparison tables
    noun: str = ""      # what an object using it is called ("Fermat finish")


class Vocabulary:
    """The values of one choice, looked up by any of their names."""

    def __init__(self, title: str, *choices: Choice):
        self.title = title
        self.choices = choices

    def __iter__(self):
        return iter(self.choices)

    def __len__(self) -> int:
        return len(self.choices)

    @property
    def keys(self) -> tuple:
        return tuple(c.key for c in self.choices)

    @property
    def props(self) -> list:
        return [c.prop for c in self.choices]

    @property
    def labels(self) -> list:
        return [c.label for c in self.choices]

    def find(self, name: str) -> Choice:
        """The choice called `name` (key, property value or label, any case); an InputError
        listing the keys otherwise."""
        wanted = str(name).strip().lower()
        for c in self.choices:
            if wanted in (c.key.lower(), c.prop.lower(), c.label.lower()):
                return c
        raise InputError(f"unknown {self.title} '{name}'", None, "choose " + ", ".join(self.keys))

    def key(self, name: str) -> str:
        return self.find(name).key

    def prop(self, name: str) -> str:
        return self.find(name).prop

    def label(self, name: str) -> str:
        return self.find(name).label


PATTERNS = Vocabulary(
    "pattern",
    Choice("fermat", "FermatSpiral", "Fermat spiral", "F", "Fermat finish"),
    Choice("zigzag", "ZigZag", "Zigzag", "Z", "Zigzag finish"),
    Choice("contour", "ContourParallel", "Contour-parallel", "C", "Contour finish"))
# The comparison's extra variant: zigzag at the flat gap everywhere (a conventional stepover).
ZIGZAG_CONSTANT = Choice("zigzag-constant", "ZigZag", "Zigzag, constant stepover", "K")
ZIGZAG_STEPOVERS = Vocabulary(
    "zigzag stepover",
    Choice("scallop", "Scallop", "Holding the scallop"),
    Choice("constant", "Constant", "Constant (flat gap)"))
KINEMATICS = Vocabulary(
    "kinematics",
    Choice("xyzac-trt", "XYZAC-TRT", "XYZAC-TRT (table tilting A, rotating C)"),
    Choice("3-axis", "3-Axis", "3-axis (a fixture per tool axis)"))
SOLVERS = Vocabulary(
    "solver",
    Choice("exact", "Exact", "Exact (proven minimum, HiGHS)"),
    Choice("greedy", "Greedy", "Greedy (Chvatal)"))
SAMPLINGS = Vocabulary(
    "orientation sampling",
    Choice("uniform", "Uniform", "Uniform (Fibonacci sphere)"),
    Choice("random", "Random", "Random"))
POSTS = Vocabulary(
    "post-processor",
    Choice("linuxcnc", "linuxcnc", "LinuxCNC"),
    Choice("grbl", "grbl", "grbl"))


def letter_of(variant: str) -> str:
    """The table letter of a pattern or comparison variant."""
    if variant == ZIGZAG_CONSTANT.key:
        return ZIGZAG_CONSTANT.letter
    return PATTERNS.find(variant).letter
