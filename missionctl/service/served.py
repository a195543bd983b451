"""A mission served live: one :class:`~missionctl.mission.MissionRun` stepped by the main thread,
read and commanded by the API's threads, journaled as it goes.

Concurrency: one lock covers the run and what is journaled of it. The mission loop holds it for
a step; a command (other than an add) holds it to apply itself. A command's batch (the command
and the events it caused) and every step's batch go, in the order taken, to the journal's
writing thread; the API answers a command only once its batch is on disk
(:class:`~missionctl.service.writer.Ticket`). The event feeds (``GET /api/events`` and the SSE
stream) only show events already on disk, so no client ever sees an event that a crash could
take back.

Nothing the operator reads or adds waits for a step (a round over a thousand open tasks can
take a while):

- the views (mission, agents, tasks) are published whole after every step and command, as
  objects never changed afterwards, and read without the lock;
- ``POST /api/tasks`` checks the task against what never changes (the fleet, the map) and the
  ids taken, journals it (the command and the task's row, open), and puts it in an inbox that
  the next step (or command) moves into the pool, under a lock of its own held for microseconds.
  The answer is the task, open. Until the step takes it, the task views show it open and a
  command on it first empties the inbox; the mission does not finish with a task in the inbox
  (:attr:`MissionRun.may_finish`).
"""

from __future__ import annotations

import dataclasses
import json
import threading
import time
from typing import Any

from pydantic import TypeAdapter

from missionctl.errors import Conflict, JournalError, MissionError, UnknownEntity
from missionctl.maps.pointcheck import task_point_ceiling_m
from missionctl.mission import MissionRun, operator
from missionctl.mission.checkpoint import agent_row, progress_row, task_row
from missionctl.mission.events import AddTask
from missionctl.mission.result import report_json
from missionctl.mission.safestop import SafeStop
from missionctl.mission.views import MissionState, TaskRecord, TaskSnapshot
from missionctl.service.hub import EventHub
from missionctl.service.journal import Journal, JournalBatch
from missionctl.service.live import JournalUnavailable
from missionctl.service.models import (
    AgentView,
    CommandResult,
    EventView,
    MissionView,
    NewTask,
    TaskEdit,
    TaskView,
    TreeNode,
)
from missionctl.service.trails import decimate, heading_deg
from missionctl.service.writer import JournalWriter, Ticket
from missionctl.spec.model import Task

__all__ = ["ServedMission"]

#: Longest wait of the loop [s] while the mission is not started or is over.
_POLL_S = 0.05
#: Agent positions and the figures of the report are journaled at least this often [s of wall].
_AGENT_ROWS_EVERY_S = 1.0
_STATUS = {"S": "SUCCESS", "F": "FAILURE", "R": "RUNNING", "-": "INVALID"}
_AGENTS = TypeAdapter(list[AgentView])


class ServedMission:
    """The live mission behind the API (a :class:`~missionctl.service.live.LiveMission`).

    Parameters
    ----------
    run:
        The mission, built (or restored from a journal) and not stepped yet.
    journal:
        Where to journal it, or None.
    journaled_seq:
        Events already in the journal (a resumed mission's).
    """

    def __init__(
        self, run: MissionRun, *, journal: Journal | None = None, journaled_seq: int = 0
    ) -> None:
        self.run = run
        self.lock = threading.RLock()
        self.hub = EventHub()
        self.journal_path = None if journal is None else str(journal.path)
        self.error: str | None = None
        self._submitted_seq = journaled_seq
        self._durable_seq = journaled_seq
        self._task_rows: dict[str, dict[str, Any]] = {}
        self._task_keys: dict[str, tuple[Any, ...]] = {}
        # A revision number per change of a task, for the live stream's task updates.
        self._task_rev = 0
        self._task_revs: dict[str, int] = {}
        self._agent_rows: dict[str, dict[str, Any]] = {}
        self._agents_at = -1e9
        self._trees: dict[tuple[str, str], list[tuple[str, str, int]]] = {}
        # The views as of the last step or command; each is replaced whole, never changed.
        self._task_views: dict[str, TaskView] = {}
        self._published_tasks: tuple[int, dict[str, TaskView], dict[str, int]] = (0, {}, {})
        self._published_mission: MissionView | None = None
        self._published_agents: tuple[list[AgentView], bytes] = ([], b"[]")
        # Tasks the API acknowledged that the pool does not hold yet, and every id taken.
        self._inbox_lock = threading.Lock()
        self._inbox: list[Task] = []
        self._unpublished: list[Task] = []  # in the pool, not yet in the published views
        self._taken = set(run.coordinator.tasks) | {
            e.task.id for e in run.pending if isinstance(e, AddTask)
        }
        run.may_finish = self._may_finish
        self._writer = JournalWriter(journal, self._on_durable)
        if journal is not None:
            self._task_rows = {t["id"]: t for t in journal.tasks()}
        with self.lock:
            self._submit(self._batch(force_rows=True))
            self._publish()

    # -- the loop ---------------------------------------------------------------------------
    def step(self) -> None:
        """One mission step, journaled and published (the move to the next one is the run's
        :meth:`advance`)."""
        with self.lock:
            self._take_inbox()
            started = self.run.clock.started
            self.run.step()
            self._submit(self._batch())
            # A fleet on other machines is listed as it joins, before the start.
            if started or self.run.clock.started or self.run.remote:
                self._publish()

    def loop(self, stop: SafeStop, *, exit_when_done: bool = False) -> None:
        """Step the mission, paced by its clock, until it is done (then, unless
        ``exit_when_done``, keep serving until a stop is asked), and journal its last state."""
        run = self.run
        while True:
            with self.lock:
                end = stop.check(run)
            if end:
                break
            if run.done or (not run.clock.started and run.state is MissionState.PAUSED):
                if (run.done and exit_when_done) or stop.control.count:
                    if run.done and run.remote:
                        self._linger()
                    break
                time.sleep(_POLL_S)  # not started yet, or over: the API still answers
                if not run.done:
                    self.step()  # starts the clock once the operator starts the mission
                else:
                    with self.lock:
                        run.keep_alive()  # agents on other machines hear that it is over
                continue
            try:
                self.step()
            except MissionError as exc:
                with self.lock:
                    self.error = str(exc)
                    try:
                        stop.failed(run, exc)
                    except MissionError:
                        break
            if not run.done:
                # Simulated vehicles move and the clock sleeps to the next step: outside the
                # lock, the API goes on answering meanwhile.
                run.advance()
        with self.lock:
            self._submit(self._batch(force_rows=True))

    def _linger(self, most_s: float = 20.0, quiet_wall_s: float = 3.0) -> None:
        """Before a served fleet over the network exits: beacon that the mission is over until
        every agent has gone quiet for ``quiet_wall_s`` (it ends when it hears so) or ``most_s``
        of wall time. Quiet for longer than a stalled TCP link (a lost segment, retransmitted
        after a growing timeout) stays quiet: an agent whose link stalled as the mission ended
        would otherwise never hear that it is over."""
        run, start = self.run, time.monotonic()
        quiet_s = quiet_wall_s * run.time_scale
        while time.monotonic() - start < most_s:
            with self.lock:
                run.keep_alive()
                now = run.clock.now_s()
                heard = [v.last_heard_s for v in run.coordinator.views.values() if v.joined]
            if all(now - t > quiet_s for t in heard):
                return
            time.sleep(_POLL_S)

    def close(self) -> dict[str, Any]:
        """The final report (also journaled under ``meta.report``); closes the journal."""
        with self.lock:
            self._take_inbox()
            report = json.loads(report_json(self.run.report()))
            batch = self._batch(force_rows=True)
            batch.meta["report"] = report
            batch.meta["state"] = self.run.state.value
            batch.meta["settled"] = self.run.done
            self._submit(batch)
        self._writer.close()
        return report

    # -- journal ----------------------------------------------------------------------------
    def _on_durable(self, seq: int) -> None:
        self._durable_seq = max(self._durable_seq, seq)
        self.hub.notify()

    def _batch(self, *, force_rows: bool = False) -> JournalBatch:
        """What changed since the last batch (call with the lock held)."""
        run, batch = self.run, JournalBatch()
        for e in run.log.since(self._submitted_seq):
            batch.events.append((e.seq, e.t_s, e.to_json()))
        for rec in run.coordinator.tasks.values():
            # A row is built only for a task that changed: its definition (a new object when
            # edited), status, holder or times. A thousand tasks, five steps a second.
            key = (id(rec.task), rec.status, rec.agent, rec.assigned_s, rec.finished_s)
            if self._task_keys.get(rec.task.id) == key:
                continue
            self._task_keys[rec.task.id] = key
            self._task_rev += 1
            self._task_revs[rec.task.id] = self._task_rev
            self._task_views[rec.task.id] = _task_view(TaskSnapshot.of(rec))
            row = task_row(rec)
            if self._task_rows.get(rec.task.id) != row:
                self._task_rows[rec.task.id] = row
                batch.tasks.append(row)
        now = time.monotonic()
        if force_rows or batch.events or now - self._agents_at >= _AGENT_ROWS_EVERY_S:
            self._agents_at = now
            for name in run.agents:
                row = agent_row(run, name)
                if self._agent_rows.get(name) != row:
                    self._agent_rows[name] = row
                    batch.agents[name] = row
            batch.progress = progress_row(run)
        return batch

    def _submit(self, batch: JournalBatch) -> Ticket:
        if batch.events:
            self._submitted_seq = batch.events[-1][0]
        return self._writer.submit(batch, self._submitted_seq)

    def _journal(self, kind: str, body: dict[str, Any]) -> None:
        """Journal a command just applied (lock held) and wait until it is on disk."""
        batch = self._batch()
        batch.commands.append((self.run.clock.now_s(), kind, body))
        ticket = self._submit(batch)
        self._publish()
        self.lock.release()
        try:
            _wait(ticket)
        finally:
            self.lock.acquire()

    # -- the inbox of added tasks -------------------------------------------------------------
    def _take_inbox(self) -> None:
        """Move the acknowledged tasks into the pool (lock held), in the order they came."""
        with self._inbox_lock:
            tasks, self._inbox = self._inbox, []
            self._unpublished += tasks
        for task in tasks:
            self.run.add_task(task)
            # Added when the operator was answered (as its journal row says), though the
            # coordinator, and its log, take it at this step.
            self.run.coordinator.tasks[task.id].added_s = task.added_at_s

    def _may_finish(self) -> bool:
        """The run's last question before it finishes: no task on its way in (a task added to
        a finished mission is taken at once, and runs it again)."""
        with self._inbox_lock:
            return not self._inbox

    # -- views ------------------------------------------------------------------------------
    def _publish(self) -> None:
        """Publish the views of the mission as it is now (lock held)."""
        run = self.run
        tasks = self._published_tasks
        if tasks[0] != self._task_rev:
            tasks = (self._task_rev, dict(self._task_views), dict(self._task_revs))
        counts: dict[str, int] = {}
        for rec in run.coordinator.tasks.values():
            counts[rec.status] = counts.get(rec.status, 0) + 1
        mission = MissionView(
            name=run.mission.name,
            state=run.state.value,
            t_s=0.0,
            policy=run.settings.policy,
            rounds=run.coordinator.rounds,
            tasks=counts,
            agents=len(run.agents),
            started=run.clock.started,
            last_event=0,
            dropped=run.coordinator.endpoint.dropped(),
            waiting_for=[]
            if run.clock.started
            else [n for n, v in run.coordinator.views.items() if not v.joined],
            stop_action=run.stop_action,
            settled=run.state is MissionState.ABORTED and run.done,
            journal=self.journal_path,
        )
        agents = self._build_agents()
        with self._inbox_lock:  # the views and the tasks still unpublished change together
            self._published_tasks, self._published_mission = tasks, mission
            self._published_agents = agents
            self._unpublished = []

    def _views(
        self,
    ) -> tuple[tuple[int, dict[str, TaskView], dict[str, int]], MissionView, list[Task]]:
        """The published task and mission views, and the acknowledged tasks not in them."""
        with self._inbox_lock:
            mission = self._published_mission
            assert mission is not None  # published in __init__
            return self._published_tasks, mission, [*self._unpublished, *self._inbox]

    def mission_view(self) -> MissionView:
        _, view, not_yet = self._views()
        update: dict[str, Any] = {
            "t_s": round(self.run.clock.now_s(), 3),
            "last_event": self._durable_seq,
        }
        pending = len(not_yet)
        if pending:
            update["tasks"] = {**view.tasks, "open": view.tasks.get("open", 0) + pending}
        return view.model_copy(update=update)

    def agents_view(self) -> list[AgentView]:
        """Every agent as the coordinator heard it by the last step."""
        return self._published_agents[0]

    def agents_json(self) -> bytes:
        """:meth:`agents_view` as JSON, serialized once per step: fifty pollers at 2 Hz would
        otherwise serialize twenty agents and their trees a hundred times a second."""
        return self._published_agents[1]

    def _build_agents(self) -> tuple[list[AgentView], bytes]:
        """Every agent as the coordinator heard it (lock held)."""
        run = self.run
        views = []
        for a in run.snapshot().agents:
            tree_type = run.coordinator.views[a.name].tree_type
            nodes = self._tree_nodes(a.name, tree_type)
            views.append(
                AgentView(
                    name=a.name,
                    position_m=list(a.position_m),
                    state=a.state,
                    executing=a.executing,
                    queue=list(a.queue),
                    link=a.link,
                    lost=a.lost,
                    command=None if a.command is None else a.command.value,
                    battery=a.battery,
                    last_heard_s=round(a.last_heard_s, 3),
                    distance_m=round(run.tracker.distance_m(a.name), 3),
                    home_m=list(run.agents[a.name].home_m()),
                    heading_deg=heading_deg(run.tracker.paths[a.name]),
                    capabilities=sorted(run.coordinator.specs[a.name].capabilities),
                    tree_type=tree_type,
                    joined=a.joined,
                    tree=[
                        TreeNode(name=name, type=kind, depth=depth, status=_STATUS[letter])  # type: ignore[arg-type]
                        for (name, kind, depth), (_, letter) in zip(nodes, a.tree, strict=False)
                    ],
                )
            )
        return views, _AGENTS.dump_json(views)

    def _tree_nodes(self, agent: str, tree_type: str) -> list[tuple[str, str, int]]:
        """The root tree's nodes in the order of a heartbeat's status letters."""
        key = (agent, tree_type)
        if key not in self._trees:
            from missionctl.bt.mission_trees import mission_trees
            from missionctl.bt.tree import walk

            library = self.run.coordinator.specs[agent].library
            root = mission_trees(library, tree_type or "inspect").root
            self._trees[key] = [(n.name, n.type, depth) for depth, n in walk(root)]
        return self._trees[key]

    def tasks_view(self) -> list[TaskView]:
        (_, views, _), _, not_yet = self._views()
        return [*views.values(), *(_pending_view(t) for t in not_yet if t.id not in views)]

    def task_view(self, task_id: str) -> TaskView:
        (_, views, _), _, not_yet = self._views()
        view = views.get(task_id)
        if view is not None:
            return view
        pending = next((t for t in not_yet if t.id == task_id), None)
        if pending is None:
            raise UnknownEntity(f"no task '{task_id}' in this mission")
        return _pending_view(pending)

    def tasks_since(self, rev: int) -> tuple[int, list[TaskView]]:
        """The latest task revision, and the tasks changed after revision ``rev`` (0: all)
        (tasks still in the inbox come with the step that takes them)."""
        (latest, views, revs), _, _ = self._views()
        return latest, [views[tid] for tid, r in revs.items() if r > rev]

    def trails(self, step_m: float) -> dict[str, list[list[float]]]:
        """Each agent's path flown so far, about one point per ``step_m``."""
        with self.lock:
            paths = {name: list(path) for name, path in self.run.tracker.paths.items()}
        return {name: decimate(path, step_m) for name, path in paths.items()}

    def events_since(self, seq: int, limit: int) -> list[EventView]:
        """Journaled events after ``seq``, at most ``limit``."""
        seq = max(seq, 0)
        events = self.run.log.since(seq)[: max(0, min(limit, self._durable_seq - seq))]
        return [EventView(seq=e.seq, **e.to_json()) for e in events]

    def last_seq(self) -> int:
        return self._durable_seq

    def report(self) -> dict[str, Any]:
        with self.lock:
            return dict(json.loads(report_json(self.run.report())))

    # -- commands ---------------------------------------------------------------------------
    def _writable(self, *, reopens: bool = False) -> None:
        """Refuse a command to a mission that is over. A new task (``reopens``) is refused only
        by an aborted one: a finished mission runs again for it."""
        state = self.run.state
        if state is MissionState.ABORTED:
            raise Conflict("the mission is aborted; it takes no more commands")
        if state is MissionState.FINISHED and not reopens:
            raise Conflict("the mission is finished; only a new task runs it again")

    def add_task(self, body: NewTask) -> TaskView:
        """Check, journal and queue a task for the next step; it never waits for a step."""
        run = self.run
        task = Task(
            id=body.id,
            location_m=_point(body.location_m),
            type=body.type,
            dwell_s=body.dwell_s,
            requires=body.requires,
            priority=body.priority,
        )
        self._writable(reopens=True)
        self._check_id(task.id)  # first, as the pool checks it: a taken id says so
        operator.check_task(
            run.coordinator,
            run.grid,
            task,
            ceiling_m=task_point_ceiling_m(run.mission, run.grid, task),
        )
        with self._inbox_lock:
            self._writable(reopens=True)
            self._check_id(task.id)  # again: another add may have taken it meanwhile
            now = run.clock.now_s()
            task = dataclasses.replace(task, added_at_s=now)
            self._taken.add(task.id)
            self._inbox.append(task)
            batch = JournalBatch()
            batch.commands.append((now, "add_task", body.model_dump()))
            batch.tasks.append(task_row(TaskRecord(task=task, added_s=now)))
            # Under the inbox lock: this batch goes to the journal before the step's that takes
            # the task, whose row then overwrites this one.
            ticket = self._writer.submit(batch, self._submitted_seq)
        if run.state is MissionState.FINISHED:
            # A finished mission is not stepped: it runs again for the task now.
            with self.lock:
                self._take_inbox()
                self._submit(self._batch())
                self._publish()
        _wait(ticket)
        return self.task_view(task.id)

    def _check_id(self, task_id: str) -> None:
        if task_id in self._taken:
            raise Conflict(f"task id '{task_id}' is already taken")

    def edit_task(self, task_id: str, body: TaskEdit) -> TaskView:
        with self.lock:
            self._take_inbox()
            self._writable()
            self.run.edit_task(
                task_id,
                location_m=None if body.location_m is None else _point(body.location_m),
                priority=body.priority,
                dwell_s=body.dwell_s,
            )
            self._journal("edit_task", {"id": task_id, **body.model_dump(exclude_none=True)})
            return self.task_view(task_id)

    def cancel_task(self, task_id: str) -> TaskView:
        with self.lock:
            self._take_inbox()
            self._writable()
            self.run.cancel_task(task_id)
            self._journal("cancel_task", {"id": task_id})
            return self.task_view(task_id)

    def command_agent(self, name: str, command: str) -> CommandResult:
        with self.lock:
            self._take_inbox()
            self._writable()
            self.run.command_agent(name, command)
            self._journal("agent_command", {"agent": name, "command": command})
        return CommandResult(detail=f"{command} sent to {name}", mission=self.mission_view())

    def control(self, action: str) -> CommandResult:
        """``start``, ``pause``, ``resume`` or ``abort`` the mission."""
        with self.lock:
            self._take_inbox()
            run = self.run
            if action == "start":
                if run.clock.started or run.state is not MissionState.PAUSED:
                    raise Conflict("the mission has already started")
                run.resume()
            elif action in ("pause", "resume"):
                self._writable()
                if not run.clock.started:
                    raise Conflict("the mission has not started; start it first")
                run.pause() if action == "pause" else run.resume()
            else:
                self._writable()
                run.abort()
            self._journal(action, {})
        return CommandResult(detail=f"mission {action}", mission=self.mission_view())


def _wait(ticket: Ticket) -> None:
    try:
        ticket.wait(30.0)
    except JournalError as exc:
        raise JournalUnavailable(f"the command was applied but not journaled: {exc}") from None


def _pending_view(task: Task) -> TaskView:
    """A task acknowledged and not yet taken into the pool: open."""
    return _task_view(TaskSnapshot.of(TaskRecord(task=task, added_s=task.added_at_s)))


def _task_view(t: TaskSnapshot) -> TaskView:
    return TaskView(
        id=t.id,
        type=t.type,
        location_m=list(t.location_m),
        dwell_s=t.dwell_s,
        priority=t.priority,
        requires=t.requires,
        status=t.status,  # type: ignore[arg-type]
        agent=t.agent,
        added_s=round(t.added_s, 3),
        assigned_s=None if t.assigned_s is None else round(t.assigned_s, 3),
        finished_s=None if t.finished_s is None else round(t.finished_s, 3),
    )


def _point(p: list[float]) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))
