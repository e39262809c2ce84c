"""The typed live interface (app/live_protocol.py): one Protocol, two sessions.

mypy checks that :class:`LiveSession` and :class:`SessionProcess` implement
``LiveSessionLike`` (the end of app/session_process.py). Here: the command list the
process proxy forwards is the Protocol's, the child refuses anything else, and the
snapshots carry exactly the keys their TypedDicts declare.
"""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pytest

from app.live_protocol import (
    COMMANDS,
    QUERIES,
    HandleLock,
    LatestSnapshot,
    LiveCommands,
    LiveQueries,
    PacingStats,
    PlayStarted,
    protocol_methods,
)
from app.realtime import RealtimeStats
from app.session import LiveSession
from app.session_process import STATUS, SessionProcess, SharedArrays, _Host
from hri_core.errors import HriError


def _keys(td: type) -> frozenset[str]:
    return frozenset(td.__required_keys__ | td.__optional_keys__)  # type: ignore[attr-defined]  # a TypedDict class


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> LiveSession:
    return LiveSession("wrist", recordings_dir=tmp_path_factory.mktemp("rec"))


def test_the_command_list_is_the_protocols() -> None:
    assert protocol_methods(LiveQueries) <= COMMANDS
    assert protocol_methods(LiveCommands) <= COMMANDS
    assert len(COMMANDS) == len(protocol_methods(LiveQueries)) + len(protocol_methods(LiveCommands))
    assert QUERIES.isdisjoint(protocol_methods(LiveCommands))


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_command_is_forwarded_with_the_protocols_signature(name: str) -> None:
    # defined in SessionProcess itself (a forwarder), not inherited from the reader;
    # the in-process session has it too (mypy checks the types of both)
    assert name in vars(SessionProcess), name
    assert callable(getattr(LiveSession, name, None)), name
    proto = LiveQueries if name in QUERIES else LiveCommands
    ours = inspect.signature(getattr(SessionProcess, name))
    declared = inspect.signature(getattr(proto, name))
    assert list(ours.parameters) == list(declared.parameters), name
    for p in ours.parameters.values():
        assert p.default == declared.parameters[p.name].default, (name, p.name)
    session_params = inspect.signature(getattr(LiveSession, name)).parameters
    assert set(declared.parameters) <= set(session_params), name


def test_the_child_refuses_what_the_protocol_does_not_declare(
    session: LiveSession, tmp_path: Path
) -> None:
    host = _Host(session, SharedArrays(tmp_path), np.zeros(len(STATUS)))
    for name in ("tick", "close", "_build", "lock", "__init__"):
        with pytest.raises(HriError, match="unknown command"):
            host.call(name, (), {})
    assert host.call("ramping", (), {}) == []
    lock = host.call("handle_lock", (), {})
    assert set(lock) == _keys(HandleLock)


def test_latest_has_exactly_the_declared_keys(session: LiveSession) -> None:
    session.reset()
    required = frozenset(LatestSnapshot.__required_keys__)  # type: ignore[attr-defined]  # a TypedDict class
    before = session.latest()
    assert set(before) == required  # no lanes' record before the first tick
    assert before["lanes"] == {}
    session.tick()
    after = session.latest()
    assert set(after) == _keys(LatestSnapshot)
    assert set(after["lanes"]) == {"fixed", "intent"}
    lane = after["lanes"]["intent"]
    layout = session.lanes["intent"].layout
    assert set(lane) == {name for name, _ in layout.fields} | {"flag_names"}


def test_play_scenario_answers_with_the_declared_keys(session: LiveSession) -> None:
    out = session.play_scenario("paper_time_varying")
    assert set(out) == _keys(PlayStarted)
    assert out["robot"] == "wrist" and out["duration_s"] > 0
    session.reset()


def test_pacing_statistics_have_exactly_the_declared_keys() -> None:
    st = RealtimeStats(ticks=10, late_ticks=1).as_dict()
    assert set(st) == _keys(PacingStats)
    assert st["late_fraction"] == pytest.approx(0.1)
