"""Teaching labs with an autograder (issue #5).

Five labs walk through Li & Ge (2014): the limb model and fixed-rest impedance (7)-(9),
the update law (17)/(18), the design of the RBF network (11)-(12), the adaptive robust
inner loop (28)-(29) and a recorded human in the loop. Each lab has a handout
(``docs/labs/labN.md``), a starter file (``docs/labs/starters/``; both ship in the wheel,
found through :mod:`hri_core.resources`) and checks (:mod:`hri_labs.checks`). No
reference solution ships here: reference solutions and the secret behind the graded
draws live in an instructor pack outside the repository (:mod:`hri_labs.pack`).

``hri lab list`` shows them; ``hri lab check N --file PATH`` grades a student's file (run
in a process of its own, reached only through :mod:`hri_labs.channel`);
``hri lab batch`` grades a folder of submissions with a pack. ``python -m hri_labs``
is the same command. The labs sit outside the numerical core: they use ``hri_core``, and
``hri_core`` never imports them. Like ``hri_core`` this package never imports the web
stack.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hri_core.resources import shipped_dir

DOCS_DIR = shipped_dir("labs")  # docs/labs/ of the checkout, or hri_data/labs/ of the wheel
STARTERS_DIR = DOCS_DIR / "starters"


@dataclass(frozen=True)
class LabInfo:
    """What ``hri lab list`` shows and what the grader needs to load a submission."""

    number: int
    title: str
    equations: str
    starter: str  # file name under docs/labs/starters/
    solution: str | None  # file name under PACK/solutions/ (None: generated)
    required: tuple[str, ...]  # names the submitted file must define
    kind: str = "python"  # "python" (a module) or "recording" (a CSV)
    optional: tuple[str, ...] = ()  # names the checks read when the file defines them

    @property
    def handout(self) -> Path:
        return DOCS_DIR / f"lab{self.number}.md"

    @property
    def page(self) -> str:
        return f"/static/labs/lab{self.number}.html"


LABS: dict[int, LabInfo] = {
    1: LabInfo(
        1,
        "Limb model and fixed-rest impedance",
        "(7)-(9)",
        "lab1_limb.py",
        "lab1_limb.py",
        ("predict_fixed_rest_force", "limb_force"),
    ),
    2: LabInfo(
        2,
        "The update law of the intention estimate",
        "(13)-(18), Remark 5",
        "lab2_update.py",
        "lab2_update.py",
        ("update_weights",),
    ),
    3: LabInfo(
        3,
        "Designing the RBF network",
        "(10)-(12)",
        "lab3_rbf.py",
        "lab3_rbf.py",
        ("P", "WIDTH", "input_scaling", "make_centers"),
        optional=("NORMALIZED_BASIS",),
    ),
    4: LabInfo(
        4,
        "The adaptive robust inner loop",
        "(19)-(29), (38)",
        "lab4_phi.py",
        "lab4_phi.py",
        ("phi", "SIGMA", "A"),
    ),
    5: LabInfo(
        5,
        "Human in the loop: record, replay, report",
        "(7)-(29), Remark 3",
        "lab5_sample_recording.csv",
        None,
        (),
        kind="recording",
    ),
}

__all__ = ["DOCS_DIR", "LABS", "STARTERS_DIR", "LabInfo"]
