"""``missionctl serve``: a mission, its API on uvicorn, its journal, and its safe stop.

The main thread steps the mission (and owns the signal handlers); uvicorn serves the API from a
second thread with its own asyncio loop. The socket is bound before anything starts, so a port
in use is a one-line error, not a traceback from a thread.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from missionctl.errors import JournalError, MissionctlError
from missionctl.mission.clock import PacedClock
from missionctl.mission.result import MissionReport
from missionctl.mission.safestop import SafeStop, StopControl
from missionctl.service.journal import Journal, input_hashes

__all__ = ["ServeOptions", "ServeResult", "check_bind", "serve"]

DEFAULT_PORT = 8765


@dataclass(frozen=True)
class ServeOptions:
    """What ``missionctl serve`` was asked for (see its ``--help``)."""

    mission: Path | None = None
    journal: Path | None = None
    resume: Path | None = None
    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    token_env: str | None = None
    time_scale: float = 1.0
    start: str = "now"
    px4: bool = False
    emulate: bool = False
    policy: str | None = None
    exit_when_done: bool = False
    max_body_bytes: int = 64 * 1024
    transport: str = "local"
    """``local``: the agents fly in this process; ``zenoh``: they are ``missionctl agent``
    processes on their own machines, and this is their coordinator."""
    zenoh_listen: tuple[str, ...] | None = None
    zenoh_connect: tuple[str, ...] | None = None
    zenoh_config: Path | None = None


@dataclass(frozen=True)
class ServeResult:
    report: dict[str, Any]
    state: str
    error: str | None


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_bind(host: str, token_env: str | None) -> str | None:
    """The bearer token to require, or None; refuses a non-loopback bind without one."""
    token = None
    if token_env is not None:
        token = os.environ.get(token_env, "")
        if len(token) < 16:
            raise MissionctlError(
                f"serve: --token-env {token_env}: the variable is unset or holds fewer than 16 "
                "characters; put a long random token in it"
            )
    if token is None and not _is_loopback(host):
        raise MissionctlError(
            f"serve: binding {host} exposes the mission to the network, so it needs a bearer "
            "token: put one in an environment variable and name it with --token-env VAR "
            "(without one, serve binds only 127.0.0.1)"
        )
    return token


def _bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise MissionctlError(f"serve: cannot listen on {host}:{port}: {exc.strerror}") from None
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def console_dir() -> Path:
    """The operator console's static files, shipped in the wheel (served at ``/``)."""
    return Path(__file__).resolve().parents[1] / "console" / "static"


def _open_journal(options: ServeOptions) -> tuple[Any, Journal | None]:
    """The mission and its journal: a new one for ``--journal``, the old one for ``--resume``."""
    from missionctl.spec import load_mission

    if options.resume is not None:
        journal = Journal.open(options.resume)
        meta = journal.meta()
        path = options.mission or Path(meta["mission_path"])
        mission = load_mission(path)
        journal.check_inputs(input_hashes(mission))
        return mission, journal
    if options.mission is None:
        raise MissionctlError("serve: name a MISSION, or a journal to --resume")
    mission = load_mission(options.mission)
    if options.journal is None:
        return mission, None
    meta = {
        "mission_path": str(options.mission.resolve()),
        "mission": mission.name,
        "inputs": input_hashes(mission),
        "options": {"policy": options.policy, "px4": options.px4, "emulate": options.emulate},
        "created_unix_s": time.time(),
    }
    return mission, Journal.create(options.journal, meta)


@contextlib.contextmanager
def _mission_run(
    options: ServeOptions, mission: Any, journal: Journal | None, log: Callable[[str], None]
) -> Iterator[Any]:
    """The :class:`MissionRun` to serve (restored from the journal when resuming)."""
    from missionctl.mission import MissionRun, load_mission_map
    from missionctl.mission.checkpoint import restore_run

    grid = load_mission_map(mission)
    progress = journal.progress() if options.resume is not None and journal else None
    policy = options.policy
    if journal is not None and options.resume is not None:
        policy = policy or journal.meta().get("options", {}).get("policy")
    paused = options.start == "paused"
    with contextlib.ExitStack() as stack:
        if options.transport == "zenoh":
            run = stack.enter_context(_remote_run(options, mission, grid, policy, paused))
        elif options.px4:
            from missionctl.px4_session import px4_session

            session = stack.enter_context(
                px4_session(
                    mission,
                    emulate=options.emulate,
                    voxel_map=grid,
                    time_scale=options.time_scale if options.emulate else 1.0,
                    on_emulator_error=log,
                    on_warning=lambda text: log(f"warning: {text}"),
                )
            )
            run = MissionRun(
                session.mission,
                policy=policy,
                vehicles=session.vehicles,
                clock=session.clock,
                voxel_map=grid,
                paused=paused,
            )
        else:
            from missionctl.dry_run import dry_run

            # The dry run steps exactly as a batch run does; the clock only paces it.
            run = dry_run(
                mission,
                policy=policy,
                voxel_map=grid,
                clock=PacedClock(options.time_scale),
                paused=paused,
            )
        if progress is not None and journal is not None:
            if options.transport == "zenoh":
                progress = _remote_progress(progress, options.time_scale)
            restore_run(
                run,
                tasks=journal.tasks(),
                agents=journal.agents(),
                progress=progress,
                events=[e for _, _, e in journal.events()],
            )
        yield run


@contextlib.contextmanager
def _remote_run(
    options: ServeOptions, mission: Any, grid: Any, policy: str | None, paused: bool
) -> Iterator[Any]:
    """The coordinator of agents on their own machines, over Zenoh."""
    from missionctl.mission import MissionRun
    from missionctl.mission.clock import WallClock
    from missionctl.protocol import COORDINATOR
    from missionctl.transport.zenoh_link import ZenohTransport

    if options.px4:
        raise MissionctlError(
            "serve: with --transport zenoh each agent flies its own vehicle "
            "(missionctl agent --px4); serve takes no --px4"
        )
    with ZenohTransport.for_mission(
        mission.zenoh,
        mission_name=mission.name,
        party=COORDINATOR,
        agents=[a.name for a in mission.agents],
        listen=options.zenoh_listen,
        connect=options.zenoh_connect,
        config_file=options.zenoh_config,
    ) as transport:
        yield MissionRun(
            mission,
            policy=policy,
            transport=transport,
            clock=WallClock(options.time_scale),
            time_scale=options.time_scale,
            bid_timeout_s=mission.zenoh.reply_timeout_s * options.time_scale,
            voxel_map=grid,
            paused=paused,
        )


def _remote_progress(progress: dict[str, Any], time_scale: float) -> dict[str, Any]:
    """A resumed coordinator of agents that flew on while it was down: its clock goes on from
    where theirs is, the journal's last time plus the wall time since, at the mission's scale."""
    unix = progress.get("unix_s")
    if unix is None:
        return progress
    return {**progress, "t_s": float(progress["t_s"]) + max(0.0, time.time() - unix) * time_scale}


def serve(
    options: ServeOptions,
    *,
    on_ready: Callable[[str], None] = lambda url: None,
    log: Callable[[str], None] = lambda message: None,
    control: StopControl | None = None,
) -> ServeResult:
    """Serve the mission until it is stopped (or done, with ``exit_when_done``).

    ``on_ready`` gets the URL once the API answers; ``log`` gets messages for the operator
    (an emulated vehicle's errors).
    """
    import uvicorn

    from missionctl.service.api import create_app
    from missionctl.service.mapview import MapSlicer, map_view
    from missionctl.service.served import ServedMission

    token = check_bind(options.host, options.token_env)
    if options.start not in ("now", "paused"):
        raise MissionctlError(f"serve: --start must be 'now' or 'paused', not '{options.start}'")
    sock = _bind(options.host, options.port)
    control = control or StopControl()
    with contextlib.ExitStack() as stack:
        stack.callback(sock.close)
        mission, journal = _open_journal(options)
        if journal is not None:
            stack.callback(lambda: _close_quietly(journal))
        run = stack.enter_context(_mission_run(options, mission, journal, log))
        served = ServedMission(
            run,
            journal=journal,
            journaled_seq=journal.last_seq() if journal is not None and options.resume else 0,
        )
        homes = {n: a.home_m() for n, a in run.agents.items()}
        app = create_app(
            served,
            map_view=map_view(run.grid, homes),
            map_slicer=MapSlicer(run.grid),
            token=token,
            allowed_hosts=None if token is not None else ("127.0.0.1", "localhost", "::1"),
            static_dir=console_dir(),
            max_body_bytes=options.max_body_bytes,
        )
        config = uvicorn.Config(
            app,
            log_level="warning",
            access_log=False,
            lifespan="off",
            timeout_graceful_shutdown=2,
        )
        server = uvicorn.Server(config)
        thread = threading.Thread(
            target=server.run, kwargs={"sockets": [sock]}, name="uvicorn", daemon=True
        )
        stop = SafeStop(control, mission.stop)
        with control.signals():
            thread.start()
            while not server.started and thread.is_alive():
                time.sleep(0.01)
            if not thread.is_alive():
                raise MissionctlError("serve: the HTTP server did not start")
            host = f"[{options.host}]" if ":" in options.host else options.host
            on_ready(f"http://{host}:{sock.getsockname()[1]}")
            try:
                served.loop(stop, exit_when_done=options.exit_when_done)
            finally:
                report = served.close()
                app.state.closing = True
                served.hub.notify()
                server.should_exit = True
                thread.join(10)
        return ServeResult(report=report, state=run.state.value, error=served.error)


def _close_quietly(journal: Journal) -> None:
    with contextlib.suppress(JournalError, Exception):
        journal.close()


def report_from_journal(path: Path) -> MissionReport:
    """``missionctl report --journal``: the report from the journal alone (no mission file)."""
    from missionctl.service.replay import journal_report

    journal = Journal.open(path)
    try:
        return journal_report(journal)
    finally:
        journal.close()
