"""GUI values from a misbehaving browser (issue #6, "Web input"): a raw viser client
sends NaN, inf, 1e12, negative values, wrong types and unknown choices into the demo's
parameter inputs and presses Apply. Every one is rejected with a visible message naming
the field, the inputs show the running values again, and the session is unchanged."""

from __future__ import annotations

import asyncio
import contextlib
import io
import math
import time
from collections.abc import Iterator
from typing import Any

import pytest
import viser
from websockets.asyncio.client import connect

from app.scene import DemoView
from app.session import LiveSession

from .browser.chromium import free_port
from .helpers import run_async
from .viser_client import CAMERA, encode


@pytest.fixture(scope="module")
def demo() -> Iterator[tuple[viser.ViserServer, DemoView, LiveSession]]:
    session = LiveSession("wrist")
    with contextlib.redirect_stdout(io.StringIO()):
        vs = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    view = DemoView(vs, session, lambda: {})
    yield vs, view, session
    vs.stop()


def _msg(uuid: str, value: Any) -> bytes:
    return encode({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})


async def _send(port: int, frames: list[bytes], settle: float = 0.6) -> None:
    proto = f"viser-v{viser.__version__}"
    async with connect(f"ws://127.0.0.1:{port}", subprotocols=[proto], max_size=None) as ws:
        for f in [encode(CAMERA), *frames]:  # a client once it has a camera
            await ws.send(f)
            await asyncio.sleep(0.05)
        end = time.monotonic() + settle  # let the callbacks run (viser's thread pool)
        with contextlib.suppress(TimeoutError):
            while time.monotonic() < end:
                await asyncio.wait_for(ws.recv(), end - time.monotonic())


BAD = [
    ("G_H", math.nan),
    ("G_H", math.inf),
    ("C_H", -math.inf),
    ("G_H", 1e12),
    ("C_H", -1.0),
    ("M_d", 0.0),
    ("alpha", -5.0),
    ("dead_zone", 1e12),
    ("p", -3),
    ("p", 10**9),
    ("M_H", 5.0),  # above the 3 kg (kg·m²) a hand and forearm could weigh
    ("M_H", math.nan),
    ("delay", 0.3),  # above the 150 ms of the slowest reflex
    ("delay", -0.01),
]


@pytest.mark.parametrize(("key", "value"), BAD)
def test_bad_gui_value_is_rejected_and_state_unchanged(demo, key: str, value: Any) -> None:  # type: ignore[no-untyped-def]
    vs, view, session = demo
    panel = view.controls
    before = session.target_params
    gains = {n: lane.limb_gains.copy() for n, lane in session.lanes.items()}
    panel.apply_md.content = ""
    run_async(
        _send(
            vs.get_port(),
            [_msg(panel.inputs[key]._impl.uuid, value), _msg(panel.btn_apply._impl.uuid, True)],
        )
    )
    shown = panel.apply_md.content  # beside Apply
    print(f"{key} = {value!r}: {shown}")
    assert "⚠" in shown and "nothing was changed" in shown and key in shown
    # the message also stands beside the field that caused it and beside Apply
    beside = panel.field_msg[key]
    assert beside.visible and "⚠" in beside.content and key in beside.content
    assert panel.apply_md.visible
    assert "⚠" not in panel.msg_md.content  # not repeated at the top, out of sight
    others = [k for k, md in panel.field_msg.items() if md.visible and k != key]
    assert others == [], others
    assert session.target_params == before
    assert session.params == before
    for n, lane in session.lanes.items():
        assert (lane.limb_gains == gains[n]).all()
    shown_value = panel.inputs[key].value
    assert shown_value == getattr(before, key), "the input shows the running value again"


def test_wrong_types_and_unknown_choices_change_nothing(demo) -> None:  # type: ignore[no-untyped-def]
    vs, view, session = demo
    panel = view.controls
    before = session.target_params
    frames = [
        _msg(panel.inputs["G_H"]._impl.uuid, "abc"),  # not a number: viser drops it
        _msg(panel.inputs["C_H"]._impl.uuid, [1, 2]),
        _msg(panel.inner_dd._impl.uuid, "no_such_loop"),
        _msg(panel.btn_apply._impl.uuid, True),
    ]
    run_async(_send(vs.get_port(), frames))
    shown = panel.apply_md.content
    print("wrong types:", shown)
    assert "⚠" in shown and "inner_loop" in shown
    assert session.target_params == before
    assert panel.inner_dd.value == before.inner_loop
    assert panel.inputs["G_H"].value == before.G_H


def test_a_good_gui_value_is_applied_and_ramped(demo) -> None:  # type: ignore[no-untyped-def]
    vs, view, session = demo
    panel = view.controls
    new = session.target_params.G_H * 1.5
    run_async(
        _send(
            vs.get_port(),
            [_msg(panel.inputs["G_H"]._impl.uuid, new), _msg(panel.btn_apply._impl.uuid, True)],
        )
    )
    assert session.target_params.G_H == pytest.approx(new)
    assert "applied G_H" in panel.msg_md.content
    assert "G_H" in session.ramping()  # ramped in, not jumped


def test_the_lane_dropdowns_switch_the_arms_and_reject_unknown_lanes(demo) -> None:  # type: ignore[no-untyped-def]
    vs, view, session = demo
    panel = view.controls
    gen = session.generation
    run_async(_send(vs.get_port(), [_msg(panel.lane_dd["intent"]._impl.uuid, "../../etc")]))
    assert session.slots["intent"].name == "intent_robust"
    assert session.generation == gen
    assert panel.lane_dd["intent"].value == "intent_robust"  # shows what runs again
    assert "right_lane" in panel.field_msg["right_lane"].content
    run_async(_send(vs.get_port(), [_msg(panel.lane_dd["intent"]._impl.uuid, "intent")]))
    try:
        assert session.slots["intent"].name == "intent"
        assert session.lanes["intent"].config.rest == "intent"
        assert view.lane_key == ("fixed", "intent")  # the view redrew its arms and panels
        assert "Intention estimation (paper)" in panel.trade_md.content
    finally:
        session.update_params({"right_lane": "intent_robust"})


def test_hand_mass_and_delay_from_the_gui_reach_the_human(demo) -> None:  # type: ignore[no-untyped-def]
    vs, view, session = demo
    panel = view.controls
    frames = [
        _msg(panel.inputs["M_H"]._impl.uuid, 0.8),
        _msg(panel.inputs["delay"]._impl.uuid, 0.1),
        _msg(panel.btn_apply_human._impl.uuid, True),
    ]
    run_async(_send(vs.get_port(), frames))
    try:
        assert session.target_params.M_H == pytest.approx(0.8)
        assert session.target_params.delay == pytest.approx(0.1)
        for lane in session.lanes.values():  # every arm carries the same hand
            assert lane.config.limb.delay == pytest.approx(0.1)
    finally:
        session.update_params({"M_H": 0.0, "delay": 0.0})
