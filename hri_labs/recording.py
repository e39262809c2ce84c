"""Recordings of the human's intention x_Hd(t) for lab 5: reading one as the browser
demo writes it, and a sample recording made by code so the lab can be done headless.

Format (``hri serve``'s Record button, ``POST /api/record/stop``): a header ``t,x_Hd_x,
x_Hd_y,x_Hd_z`` (Panda, metres in the robot's base frame) or ``t,x_Hd_angle`` (wrist,
radians), then one row per sample, ``t`` in seconds from the start.

``python -m hri_labs.recording OUT.csv`` writes the sample recording (the file
shipped as ``docs/labs/starters/lab5_sample_recording.csv`` was made this way and a test
checks that it still is what this code makes).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PANDA_HEADER = ("t", "x_Hd_x", "x_Hd_y", "x_Hd_z")
WRIST_HEADER = ("t", "x_Hd_angle")
SAMPLE_RATE = 100.0  # [Hz] of the sample recording
SAMPLE_SEED = 5


@dataclass
class RecordingData:
    header: tuple[str, ...]
    t: np.ndarray  # (T,)
    x: np.ndarray  # (T, n)

    @property
    def robot(self) -> str:
        return "panda" if self.x.shape[1] == 3 else "wrist"


class RecordingError(ValueError):
    """A recording that cannot be read: ``hint`` says what to fix."""

    def __init__(self, message: str, hint: str = "") -> None:
        super().__init__(message)
        self.hint = hint


def read_header(path: Path) -> tuple[str, ...]:
    with path.open(encoding="utf-8", newline="") as fh:
        first = fh.readline()
    return tuple(c.strip() for c in first.strip().split(","))


HEADERS_TEXT = ",".join(PANDA_HEADER) + " (Panda) or " + ",".join(WRIST_HEADER) + " (wrist)"


def _check_raw_header(path: Path) -> None:
    """A byte-order mark or spaces around the column names: the replay reads the header
    exactly, so say which it is."""
    raw = path.read_bytes()[:4096]
    if raw.startswith(b"\xef\xbb\xbf"):
        raise RecordingError(
            "the file starts with a UTF-8 byte-order mark (BOM, shown as \\ufeff) before "
            "the header",
            'Excel\'s "CSV UTF-8" adds it; save as plain "CSV (comma delimited)", or '
            "delete the invisible first character in a text editor",
        )
    first = raw.split(b"\n", 1)[0].rstrip(b"\r").decode("utf-8", "replace")
    cells = first.split(",")
    spaced = [c for c in cells if c != c.strip()]
    if spaced and tuple(c.strip() for c in cells) in (PANDA_HEADER, WRIST_HEADER):
        raise RecordingError(
            f"the header {first!r} has spaces around the column name {spaced[0]!r}",
            f"write the header without spaces: {HEADERS_TEXT}",
        )


def read_recording(path: Path) -> RecordingData:
    """Parse a recording; raise :class:`RecordingError` naming the first bad line."""
    _check_raw_header(path)
    header = read_header(path)
    if header not in (PANDA_HEADER, WRIST_HEADER):
        try:
            numeric = all(math.isfinite(float(c)) or True for c in header)
        except ValueError:
            numeric = False
        if numeric:
            raise RecordingError(
                "the first line holds numbers: the header is missing",
                "the first line must be "
                + ",".join(PANDA_HEADER)
                + " (Panda) or "
                + ",".join(WRIST_HEADER)
                + " (wrist)",
            )
        hint = (
            "a recording of hri serve starts with "
            + ",".join(PANDA_HEADER)
            + " (Panda) or "
            + ",".join(WRIST_HEADER)
            + " (wrist)"
        )
        if any(c.startswith(("fixed.", "intent.")) for c in header):
            hint += "; this looks like the telemetry.csv of a run, not a recording"
        raise RecordingError(f"unexpected header {','.join(header)[:80]!r}", hint)
    rows: list[list[float]] = []
    with path.open(encoding="utf-8", newline="") as fh:
        fh.readline()
        for lineno, line in enumerate(fh, start=2):
            if not line.strip():
                continue
            cells = line.strip().split(",")
            if len(cells) != len(header):
                raise RecordingError(
                    f"line {lineno} has {len(cells)} values, the header {len(header)}",
                    "every row needs t and one value per axis",
                )
            try:
                vals = [float(c) for c in cells]
            except ValueError:
                raise RecordingError(
                    f"line {lineno} holds something that is not a number: {line.strip()[:60]!r}",
                    "only numbers after the header",
                ) from None
            if not all(math.isfinite(v) for v in vals):
                raise RecordingError(
                    f"line {lineno} holds NaN or inf: {line.strip()[:60]!r}",
                    "a non-finite target cannot be replayed; cut that part out",
                )
            rows.append(vals)
    if len(rows) < 2:
        raise RecordingError(f"only {len(rows)} data row(s)", "record for a few seconds")
    a = np.asarray(rows, dtype=float)
    return RecordingData(header, a[:, 0], a[:, 1:])


# ------------------------------------------------------------------------------ sample
def _min_jerk(t: np.ndarray, start: float, duration: float) -> np.ndarray:
    s = np.clip((t - start) / duration, 0.0, 1.0)
    out: np.ndarray = 10 * s**3 - 15 * s**4 + 6 * s**5
    return out


def panda_home() -> np.ndarray:
    """The Panda handle's start position [m] (the plant's home posture)."""
    from hri_core.plants.panda import PandaPlant

    plant = PandaPlant(dt=1e-3)
    plant.reset(None)
    x, *_ = plant.kinematics()
    return np.array(x, dtype=float)


def sample_path(home: np.ndarray, seed: int = SAMPLE_SEED) -> tuple[np.ndarray, np.ndarray]:
    """A human-like guided motion of the Panda handle, 7 s at 100 Hz: rest, a reach
    sideways and down with an overshoot and a correction (superposed minimum-jerk
    submovements), a hold with physiological tremor (~9 Hz, 0.4 mm) and slow drift, a
    hesitant return (a pause half-way), rest."""
    rng = np.random.default_rng(seed)
    home = np.round(np.asarray(home, dtype=float), 6)  # [m] to the micrometre
    t = np.arange(0.0, 7.0 + 1e-9, 1.0 / SAMPLE_RATE)
    d1 = np.array([0.04, 0.20, -0.10])  # [m] reach
    over = np.array([0.0, 0.018, -0.01])  # [m] overshoot, corrected
    mid = np.array([0.02, 0.09, -0.05])  # [m] where the return hesitates
    x = (
        d1[None, :] * _min_jerk(t, 0.6, 1.4)[:, None]
        + over[None, :] * (_min_jerk(t, 1.5, 0.5) - _min_jerk(t, 2.0, 0.6))[:, None]
        + (mid - d1)[None, :] * _min_jerk(t, 3.4, 1.0)[:, None]
        + (-mid)[None, :] * _min_jerk(t, 4.9, 1.1)[:, None]
    )
    phases = rng.uniform(0.0, 2 * np.pi, (3, 3))
    tremor = np.zeros_like(x)
    for k, (f_hz, amp) in enumerate(((8.7, 4e-4), (0.35, 1.5e-3), (0.9, 8e-4))):
        tremor += amp * np.sin(2 * np.pi * f_hz * t[:, None] + phases[k][None, :])
    ramp = np.clip(t / 0.5, 0.0, 1.0)[:, None]  # the hand settles on the handle first
    return t, home[None, :] + x + ramp * (tremor - tremor[0][None, :])


def write_sample_recording(path: Path, home: np.ndarray | None = None) -> Path:
    """Write the sample recording (deterministic) to ``path``."""
    t, x = sample_path(panda_home() if home is None else home)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [",".join(PANDA_HEADER)]
    lines += [
        f"{ti:.6f}," + ",".join(f"{v:.9g}" for v in row) for ti, row in zip(t, x, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m hri_labs.recording",
        description="Write the sample Panda recording of lab 5 (made by code, deterministic).",
    )
    ap.add_argument("out", help="CSV file to write")
    args = ap.parse_args(argv)
    out = write_sample_recording(Path(args.out))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
