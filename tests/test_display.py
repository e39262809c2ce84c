"""Rounding noise is not shown as data (issue #14, item 2): a lane at rest displays 0 in
its panel, and its force chart keeps at least the minimum y-range of its unit. Also the
GUI follows the server (item 5): an autoplay started through the session (as the REST
API does) selects its scenario in the dropdown and the message says it ended."""

from __future__ import annotations

import contextlib
import io
import re
from collections.abc import Iterator

import numpy as np
import pytest
import viser

from app.display import MIN_SPAN, fmt, fmt_list, y_range
from app.scene import DemoView
from app.session import LiveSession

from .browser.chromium import free_port


def test_threshold_rule() -> None:
    assert fmt(5.66e-16, "N") == "0 N"
    assert fmt(-5.66e-16, "N") == "0 N"  # no "-0"
    assert fmt(6.88e-31, "J") == "0 J"
    assert fmt(0.0123, "N") == "0.0123 N"
    assert fmt(2e-6, "N") == "2e-06 N"  # above the threshold: shown as it is
    assert fmt_list([8.3e-58, 4.15e-61, 0.971]) == "[0, 0, 0.971]"
    lo, hi = y_range([[1e-16, -3e-16, 2e-16]], "N")
    assert hi - lo == pytest.approx(MIN_SPAN["N"]) and lo < 0 < hi
    lo, hi = y_range([[0.0, 10.0]], "N")  # real data: covered, not clipped
    assert lo <= 0.0 and hi >= 10.0
    lo, hi = y_range([[0.307, 0.3070001]], "m", center=0.307)  # around the start position
    assert hi - lo == pytest.approx(MIN_SPAN["m"]) and lo < 0.307 < hi


@pytest.fixture(scope="module")
def demo() -> Iterator[tuple[DemoView, LiveSession]]:
    session = LiveSession("panda")
    with contextlib.redirect_stdout(io.StringIO()):
        vs = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    view = DemoView(vs, session, lambda: {})
    yield view, session
    vs.stop()


def _tick(session: LiveSession, seconds: float) -> None:
    for _ in range(round(seconds / session.dt)):
        session.tick()


def test_a_lane_at_rest_shows_zero_and_its_force_chart_keeps_a_minimum_range(demo) -> None:  # type: ignore[no-untyped-def]
    view, session = demo
    session.reset()
    _tick(session, 1.0)
    view.update_panels()
    hist = view.histories.hist
    for name in ("fixed", "intent"):
        panel = view.lane_panels[name]
        raw = hist[name].metrics()
        print(name, "raw at rest:", raw)
        assert raw["peak_abs_force"] < 1e-6  # at rest: residues only
        text = panel.metrics_md.content
        print(name, "shown:", text)
        assert "peak ‖f‖ **0 N**" in text and "RMS ‖f‖ **0 N**" in text
        assert "human work ∫|f·ẋ|dt **0 J**" in text
        assert not re.search(r"\de-\d", text), "a residue printed in e-notation"
        # the chart autoscales, but its soft limits keep the minimum span (uPlot mode 1)
        rng = panel.force_plot.scales["y"]["range"]
        assert rng["min"]["mode"] == rng["max"]["mode"] == 1
        assert rng["max"]["soft"] - rng["min"]["soft"] >= MIN_SPAN["N"]
        lo, hi = y_range(panel.force_plot.data[1:], "N")
        assert hi - lo >= MIN_SPAN["N"]
        flat = [max(abs(v) for v in col) for col in panel.force_plot.data[1:]]
        assert max(flat) == 0.0  # residues drawn as 0, not as a force


def test_autoplay_started_elsewhere_updates_dropdown_and_message(demo) -> None:  # type: ignore[no-untyped-def]
    view, session = demo
    c = view.controls
    other = next(n for n in session.scenario_names() if n != c.scenario_dd.value and "panda" in n)
    session.play_scenario(other)  # as POST /api/scenarios/{name}/play does
    _tick(session, 0.05)
    view.update_panels()
    assert c.scenario_dd.value == other
    assert f"playing {other}" in c.msg_md.content
    assert c.descriptions[other] and c.descriptions[other] in c.scenario_md.content
    session.set_handle(session.home, source="api")  # any handle input ends the autoplay
    _tick(session, 0.05)
    view.update_panels()
    assert "ended" in c.msg_md.content and "playing" not in c.msg_md.content


class _FakeCamera:
    """What DemoView reads and writes of a viser client's camera."""

    def __init__(self, client: object, aspect: float) -> None:
        self.client = client
        self.aspect = aspect
        self.fov = 1.309  # [rad] 75°
        self.position = (9.0, 9.0, 9.0)
        self.look_at = (0.0, 0.0, 0.0)
        self.up_direction = (0.0, 0.0, 1.0)

    def on_update(self, _cb: object) -> None:
        pass


class _FakeClient:
    def __init__(self, cid: int, aspect: float) -> None:
        self.client_id = cid
        self.camera = _FakeCamera(self, aspect)


def test_a_canvas_reshaped_under_an_unmoved_view_is_always_framed_again(demo) -> None:  # type: ignore[no-untyped-def]
    """A slow browser docks its panels one by one, long after it connected: each new
    canvas shape reframes the view while the user has not moved it, however many there
    were; once the user moves the camera, a reshape leaves their view alone."""
    from app.scene import FRAME_SETTLE_S, MAX_AUTO_REFRAMES, camera_for

    view, _session = demo
    # canvases between PORTRAIT_ASPECT and the scene's own shape: the framing depends on
    # the width (on portrait ones it is framed in the top TOP_WINDOW by its height)
    client = _FakeClient(990_001, 1.3)
    cam = client.camera
    view.reset_view(client)
    aspect0, since = view._framed[client.client_id]
    view._framed[client.client_id] = (aspect0, since - 10 * FRAME_SETTLE_S)  # settled
    for k in range(MAX_AUTO_REFRAMES + 3):
        before = cam.position
        cam.aspect = 1.3 * 0.95 ** (k + 1)
        view._camera_moved(cam)
        want, _ = camera_for("panda", cam.fov, cam.aspect)
        assert cam.position == pytest.approx(tuple(want)), k
        assert cam.position != pytest.approx(before), k  # a new framing, not the old one
    # a report sent before our last framing reached the browser: an older position of
    # ours and the new shape; still our view, so it is framed for that shape
    older = view._ours[client.client_id][-2]
    cam.position = tuple(older)
    cam.aspect = 0.6
    view._camera_moved(cam)
    want, _ = camera_for("panda", cam.fov, 0.6)
    assert cam.position == pytest.approx(tuple(want))
    cam.position = (3.0, -2.0, 1.5)  # the user moved it
    cam.aspect = 0.8
    view._camera_moved(cam)
    assert cam.position == (3.0, -2.0, 1.5)


class _ViserLikeCamera(_FakeCamera):
    """Like viser's camera handle: a position is sent to the browser only when it
    differs from the last one known (set by us or reported by the browser)."""

    def __init__(self, client: object, aspect: float, position: tuple[float, ...]) -> None:
        self._position: tuple[float, ...] = ()
        self.sent: list[tuple[float, ...]] = []
        super().__init__(client, aspect)  # (sets a placeholder position)
        self._position, self.sent = tuple(position), []

    @property  # type: ignore[override]
    def position(self) -> tuple[float, ...]:
        return self._position

    @position.setter
    def position(self, value: tuple[float, ...]) -> None:
        if len(value) != len(self._position) or not np.allclose(value, self._position):
            self.sent.append(tuple(value))
        self._position = tuple(value)

    def report(self, position: tuple[float, ...], aspect: float) -> None:
        """A camera message from the browser: what it showed when it sent it."""
        self._position, self.aspect = tuple(position), aspect


def test_a_framing_overtaken_by_an_older_one_is_sent_again(demo) -> None:  # type: ignore[no-untyped-def]
    """Measured in a full browser run under load: the first framing (for the canvas
    before the panels docked) reached the browser after the reframe for the docked
    canvas had been skipped, because the browser's report still showed the initial
    camera, which that reframe equals. The view must end framed for the canvas."""
    from app.scene import DEFAULT_ASPECT, camera_for

    view, _session = demo
    initial = tuple(float(v) for v in view.server.initial_camera.position)
    client = _FakeClient(990_002, 1366 / 768)
    cam = _ViserLikeCamera(client, 1366 / 768, initial)
    client.camera = cam
    view.reset_view(client)  # the first report: the full-width canvas
    wide, _ = camera_for("panda", cam.fov, 1366 / 768)
    assert cam.sent[-1] == pytest.approx(tuple(wide))
    cam.report(initial, DEFAULT_ASPECT)  # the panels docked; the framing not applied yet
    view._camera_moved(cam)
    cam.report(tuple(wide), DEFAULT_ASPECT)  # now the browser applies the old framing
    view._camera_moved(cam)
    want, _ = camera_for("panda", cam.fov, DEFAULT_ASPECT)
    assert cam.position == pytest.approx(tuple(want))
    assert cam.sent[-1] == pytest.approx(tuple(want))  # and it was sent to the browser
    n = len(cam.sent)
    cam.report(tuple(want), DEFAULT_ASPECT)  # the browser shows it: nothing more to send
    view._camera_moved(cam)
    assert len(cam.sent) == n


def test_lane_labels_stack_while_any_canvas_is_narrow(demo) -> None:  # type: ignore[no-untyped-def]
    """The two lane titles side by side need ~350 px: while any client's canvas is
    narrower than STACK_ASPECT the right-hand lane's labels are raised above the left-hand
    one's, down again once every canvas is at least UNSTACK_ASPECT (between the two they
    stay); a client that leaves no longer counts, and a rebuild keeps the layout."""
    from app.scene import LABEL_STACK, LABEL_Z, STACK_ASPECT, UNSTACK_ASPECT

    view, _session = demo
    for cid in set(view._aspects) | set(view._widths):  # the other tests' fake clients
        view._fit_labels(cid, None)

    def heights() -> dict[str, list[float]]:
        assert view.arms is not None
        return {lane: [float(h.position[2]) for h in hs] for lane, hs in view.arms.labels.items()}

    low, high = LABEL_Z["panda"], LABEL_Z["panda"] + LABEL_STACK["panda"]
    wide, mid, narrow = UNSTACK_ASPECT + 0.05, (STACK_ASPECT + UNSTACK_ASPECT) / 2, 0.33
    view._fit_labels(880_001, wide)
    assert heights() == {"fixed": [low, low], "intent": [low, low]}
    view._fit_labels(880_002, narrow)  # a portrait tablet joins
    assert heights() == {"fixed": [low, low], "intent": [pytest.approx(high)] * 2}
    view._fit_labels(880_002, mid)  # between the two thresholds: as it was
    assert view.arms is not None and view.arms.stacked
    view._fit_labels(880_002, wide)
    assert heights()["intent"] == [low, low]
    view._fit_labels(880_002, narrow)
    view._fit_labels(880_002, None)  # it left: only the wide client counts
    assert heights()["intent"] == [low, low]
    view._fit_labels(880_003, float("nan"))  # not a canvas: ignored
    assert heights()["intent"] == [low, low]
    view._fit_labels(880_003, narrow)
    view.rebuild()  # e.g. a robot or lane switch: the new labels are stacked too
    assert heights() == {"fixed": [low, low], "intent": [pytest.approx(high)] * 2}
    for cid in (880_001, 880_003):
        view._fit_labels(cid, None)
    assert heights()["intent"] == [low, low]


def test_lane_labels_move_inward_while_any_canvas_is_too_thin_for_a_title(demo) -> None:  # type: ignore[no-untyped-def]
    """Below CENTER_WIDTH px a title above its arm runs off the canvas: the labels are
    stacked and moved LABEL_INWARD of the way to the centre line, back beside their arms
    once every canvas is at least UNCENTER_WIDTH px wide (between the two they stay);
    a client that leaves no longer counts, a width of 0 (not reported) is ignored, and a
    rebuild keeps the layout."""
    from app.scene import (
        CENTER_WIDTH,
        LABEL_INWARD,
        LABEL_STACK,
        LABEL_Z,
        LANE_Y,
        UNCENTER_WIDTH,
        UNSTACK_ASPECT,
    )

    view, _session = demo
    for cid in set(view._aspects) | set(view._widths):  # the other tests' fake clients
        view._fit_labels(cid, None)

    def where() -> dict[str, list[tuple[float, float]]]:
        assert view.arms is not None
        return {
            lane: [(float(h.position[1]), float(h.position[2])) for h in hs]
            for lane, hs in view.arms.labels.items()
        }

    low, high = LABEL_Z["panda"], LABEL_Z["panda"] + LABEL_STACK["panda"]
    beside = {"fixed": [(0.0, low)] * 2, "intent": [(0.0, low)] * 2}
    inward = {
        lane: [(pytest.approx(-LANE_Y[lane] * LABEL_INWARD), pytest.approx(z))] * 2
        for lane, z in (("fixed", low), ("intent", high))
    }
    wide = UNSTACK_ASPECT + 0.05  # an aspect that alone would not stack them
    view._fit_labels(880_011, wide, 1200.0)
    assert where() == beside
    view._fit_labels(880_012, wide, CENTER_WIDTH - 60.0)  # a thin canvas joins
    assert where() == inward
    view._fit_labels(880_012, wide, (CENTER_WIDTH + UNCENTER_WIDTH) / 2)  # in between
    assert where() == inward
    view._fit_labels(880_012, wide, UNCENTER_WIDTH + 10.0)
    assert where() == beside
    view._fit_labels(880_012, wide, 0.0)  # no width reported: the last one stands
    assert where() == beside
    view._fit_labels(880_012, wide, CENTER_WIDTH - 60.0)
    view.rebuild()  # the new labels are moved too
    assert where() == inward
    view._fit_labels(880_012, None)  # it left: only the wide client counts
    assert where() == beside
    view._fit_labels(880_011, None)


def test_label_scale_fits_the_widest_label_in_steps() -> None:
    """label_scale: 1 while the widest label fits LABEL_FIT of the canvas; below, the
    largest step that fits, never under MIN_LABEL_SCALE; an unknown width (inf) is 1."""
    from app.scene import (
        LABEL_FIT,
        LABEL_PX_PER_CHAR,
        LABEL_SCALE_STEP,
        MIN_LABEL_SCALE,
        label_scale,
    )

    labels = [("x" * 20, 1.35), ("y" * 40, 0.9)]  # 20·1.35 = 27 < 40·0.9 = 36: the second
    widest = 40 * 0.9 * LABEL_PX_PER_CHAR
    assert label_scale(float("inf"), labels) == 1.0
    assert label_scale(widest / LABEL_FIT, labels) == 1.0
    assert label_scale(widest / LABEL_FIT * 2.0, labels) == 1.0  # never grows
    for frac in (0.97, 0.8, 0.61, 0.55):
        k = label_scale(widest / LABEL_FIT * frac, labels)
        assert k * widest <= widest * frac + 1e-9  # fits
        assert (k + LABEL_SCALE_STEP) * widest > widest * frac  # the largest step that does
        assert k == pytest.approx(round(k / LABEL_SCALE_STEP) * LABEL_SCALE_STEP)
    assert label_scale(widest / LABEL_FIT * 0.2, labels) == MIN_LABEL_SCALE
    assert label_scale(100.0, []) == 1.0


def test_lane_label_fonts_shrink_for_the_thinnest_canvas(demo) -> None:  # type: ignore[no-untyped-def]
    """A canvas too thin for the centred titles shrinks every lane label's font by the
    same factor (label_scale of the thinnest canvas); it grows back only from
    LABEL_REGROW times the width that allows it; a rebuild keeps it; once the thin
    client leaves, the labels are back at their own sizes."""
    from app.scene import LABEL_REGROW, LANE_LABEL_STYLE, UNSTACK_ASPECT, label_scale

    view, _session = demo
    for cid in set(view._aspects) | set(view._widths):  # the other tests' fake clients
        view._fit_labels(cid, None)

    def fonts() -> list[float]:
        assert view.arms is not None
        return [float(h.font_screen_scale) for hs in view.arms.labels.values() for h in hs]

    base = [s for _n, _a, s in LANE_LABEL_STYLE] * 2
    wide = UNSTACK_ASPECT + 0.05
    view._fit_labels(880_021, wide, 1200.0)
    assert fonts() == pytest.approx(base)
    view._fit_labels(880_022, wide, 160.0)  # a 600 px window's view
    assert view.arms is not None
    k = label_scale(160.0, view.arms.texts)
    assert k < 0.95  # the robust lane's title does not fit 160 px at its own size
    assert fonts() == pytest.approx([b * k for b in base])
    # a little wider: one step larger would fit, but not with LABEL_REGROW to spare
    wider = next(w for w in np.arange(160.0, 400.0, 0.25) if label_scale(w, view.arms.texts) > k)
    assert label_scale(wider / LABEL_REGROW, view.arms.texts) == k
    view._fit_labels(880_022, wide, wider)
    assert fonts() == pytest.approx([b * k for b in base])
    view._fit_labels(880_022, wide, wider * LABEL_REGROW * 1.01)  # now it grows
    k2 = label_scale(wider * 1.01, view.arms.texts)
    assert k2 > k and fonts() == pytest.approx([b * k2 for b in base])
    view._fit_labels(880_022, wide, 160.0)  # and shrinks at once
    assert fonts() == pytest.approx([b * k for b in base])
    view.rebuild()
    assert fonts() == pytest.approx([b * k for b in base])
    view._fit_labels(880_022, None)
    assert fonts() == pytest.approx(base)
    view._fit_labels(880_021, None)
