"""The kinescore service on a Zenoh session: sensor frames in, live scores out, many sessions at once.

A Service is one worker: it has an id, announces itself (cluster.py), and runs the sessions placed on
it — a start request is answered by the one live worker the placement rule names, so that any number
of `kinescore serve` processes on one Zenoh network share the sessions (docs/protocol.md, "Workers").
It subscribes to the sensors of its own sessions only (frames.py); each frame runs through its
sensor's sessions on the frame thread of that sensor (live.py), so that each Session sees its frames
in order and on one thread (a lock per session also guards the summary queryable and control).
Sessions do not depend on any client: they live until their set is complete, a stop request, an idle
timeout or the worker's shutdown, and each finished session is published, kept for late summary
queries and appended to a JSONL log (session_log.py: checkpoints of running sessions, the index
rebuilt at start-up, ids never given twice). Checkpoints also go to the other workers, and when a
worker dies the survivors take its sessions over from them (resume.py).

Isolation (docs/security.md): a session has an owner, read from the control key
(`kinescore/control/{owner}/start`, which a secure deployment's ACL lets only the certificate of that
name use); an owner's sessions are named `{owner}.<hex>` and only it may stop them. Limits.py says how
many sessions a worker and a client may run and how fast a sensor may send. Results are put with
congestion control DROP: a subscriber that does not read fills only its own link's queue.

This module keeps what every part reads and writes under one lock (the running sessions, sessions by
sensor, finished summaries, ids used); the parts with their own state are beside it: frames.py (the
subscriptions and frame threads), live.py (one session's frame), queries.py (the control thread),
cluster.py (the other workers), resume.py (a session taken over).
"""

from __future__ import annotations

import datetime
import logging
import os
import socket
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

from kinescore import messages as msg
from kinescore.filter.cekf import warm_up as warm_up_filter
from kinescore.session import Session
from kinescore.transport import keys
from kinescore.transport.cluster import Cluster, default_worker_id
from kinescore.transport.config import FRAME_THREADS
from kinescore.transport.deployment import Deployment
from kinescore.transport.frames import POLL_S, FrameThreads
from kinescore.transport.limits import Limits, SensorRateLimit, return_freed_memory
from kinescore.transport.live import Live, declare_outputs
from kinescore.transport.queries import ControlThread, declare_queries
from kinescore.transport.resume import resume_fields, resumed_session
from kinescore.transport.session_log import SessionLog, log_record, now_iso

log = logging.getLogger("kinescore.serve")
JSON = zenoh.Encoding.APPLICATION_JSON
DROP = zenoh.CongestionControl.DROP
FINISHED_KEPT = 1000  # finished sessions whose summary stays queryable (kept as JSON bytes, ~3 kB each)
HOUSEKEEPING_S = 0.5  # how often idle sessions are looked for
SLOW_PUT_S = 0.0005  # a put that took this long waited for a full link queue (its subscriber is slow)


class Service:
    """Runs Sessions on frames from `kinescore/sensor/*/skeleton` and publishes their results on `zsession`.

    frame_rate_hz: frame results per second and session (None: every frame).
    log_path: JSONL file each finished session's summary is appended to (None: no log); its
    checkpoints go beside it, and both are read back at start (session_log.py). One worker per log.
    limits: sessions per worker and client, idle timeout, frames a second per sensor.
    deployment: a secure deployment's clients: an owner must be a game, on its own sensors.
    worker_id: this worker's id among the others on the Zenoh network (default `{host}-{pid}`).
    """

    def __init__(
        self,
        zsession: zenoh.Session,
        *,
        frame_rate_hz: float | None = None,
        log_path: str | Path | None = None,
        frame_threads: int = FRAME_THREADS,
        limits: Limits | None = None,
        deployment: Deployment | None = None,
        worker_id: str | None = None,
        poll_s: float = POLL_S,
    ) -> None:
        if frame_rate_hz is not None and not frame_rate_hz > 0:
            raise ValueError(f"frame rate must be positive (Hz), got {frame_rate_hz}")
        if frame_threads < 1:
            raise ValueError(f"frame_threads must be at least 1, got {frame_threads}")
        warm_up_filter()  # before any frame: the first frames of the first sessions must not wait for a compiler
        self.zsession = zsession
        self.worker_id = keys.check_id(worker_id or default_worker_id(), "worker id")
        self.frame_interval = 0.0 if frame_rate_hz is None else 1.0 / frame_rate_hz
        self.log_path = Path(log_path) if log_path is not None else None
        self.limits = limits if limits is not None else Limits(max_frame_rate_hz=None)
        self.deployment = deployment
        self._rate_limit = (
            SensorRateLimit(self.limits.max_frame_rate_hz) if self.limits.max_frame_rate_hz is not None else None
        )
        self._lock = threading.RLock()  # guards the dicts below
        self._running: dict[str, Live] = {}
        self._by_sensor: dict[str, list[Live]] = {}
        self._control = ControlThread()
        self._closed = False
        self._rejected_logged: dict[str, float] = {}
        self._dropped_logged: dict[str, float] = {}
        self.slow_puts = 0  # puts that waited for a full link queue (counted; Zenoh drops beyond its wait)
        self.frames_in = 0  # sensor frames run through sessions (the worker's load message)
        self._started_at = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        self._ended_since_trim = 0
        self._housekeeping_stop = threading.Event()
        self._frames = FrameThreads(zsession, frame_threads, self._on_frame, poll_s)
        self._finished: OrderedDict[str, tuple[str | None, bytes]] = OrderedDict()
        self._used_ids: set[str] = set()
        self.cluster = Cluster(zsession, self.worker_id, self._load, self._on_orphans)
        self._session_log = SessionLog(self.log_path, keep_finished=FINISHED_KEPT)
        recovered = self._session_log.recover(lambda sid: self.cluster.holder(sid) is not None)
        # Finished sessions: id -> (owner, summary JSON); every id this service or its log ever gave out.
        with self._lock:
            self._finished.update(recovered.finished)
            self._used_ids.update(recovered.used_ids)
        if recovered.finished or recovered.interrupted or recovered.moved:
            log.info(
                "session log %s: %d sessions known, %d cut off by a crash recorded as interrupted, %d taken over",
                self.log_path, len(recovered.used_ids), len(recovered.interrupted), len(recovered.moved),
            )  # fmt: skip
        if recovered.bad_lines:
            log.warning("session log %s: %d lines that are not sessions left out", self.log_path, recovered.bad_lines)
        self._handover = ControlThread("kinescore-handover")
        self._queryables = declare_queries(self, self._control, self._handover)
        self._housekeeper = threading.Thread(target=self._housekeeping, name="kinescore-housekeeping", daemon=True)
        self._housekeeper.start()

    # ------------------------------------------------------------------------------------- control

    def start_session(self, request: msg.StartRequest, owner: str | None = None) -> msg.StartReply:
        """Create and register a session for `owner`; ControlError saying why when it cannot be honoured."""
        sensor_id = self._check_ids(request, owner)
        self._check_allowed(owner, sensor_id)
        exercise = msg.check_exercise(request.exercise)
        session_id = request.session_id or (f"{owner}." if owner else "") + uuid.uuid4().hex
        self._check_free(session_id, owner)
        try:
            session = Session(exercise, height_m=request.height_m, session_id=session_id, overrides=request.overrides)
        except ValueError as exc:
            raise msg.ControlError(
                "bad_profile", f"exercise {exercise!r} with set={request.overrides}: {exc}"
            ) from None
        publishers, token = declare_outputs(self.zsession, session_id)
        resume = {"overrides": dict(request.overrides), "height_m": request.height_m}
        live = Live(
            session=session, sensor_id=sensor_id, owner=owner, publishers=publishers, token=token, request=resume
        )
        try:
            self._register(live, check=True)
        except msg.ControlError:
            live.undeclare()  # outside the lock: Zenoh is never called with it held (its threads take it)
            raise
        with live.lock:
            live.publish_status(self, force=True)
            self.checkpoint(live)  # a session cut off before its first repetition still leaves a record
        log.info("session %s started: %s on sensor %s for %s", session_id, exercise, live.sensor_id, owner or "-")
        return msg.StartReply(session_id=session_id, sensor_id=live.sensor_id, exercise=exercise)

    def _register(self, live: Live, check: bool, history: bool = False) -> None:
        with self._lock:
            if check:
                self._check_free(live.session_id, live.owner)  # again: shutdown, the same id or other starts came
            self._running[live.session_id] = live
            self._used_ids.add(live.session_id)
            self._by_sensor.setdefault(live.sensor_id, []).append(live)
        self._frames.add_sensor(live.sensor_id, history=history)

    def _check_free(self, session_id: str, owner: str | None) -> None:
        with self._lock:
            if self._closed:
                raise msg.ControlError("internal", "the service is shutting down")
            if session_id in self._used_ids or self.cluster.known_id(session_id):
                raise msg.ControlError(
                    "session_exists",
                    f"session_id {session_id!r} has been used on this service or another worker (ids are never given twice); "
                    "leave it out to get a fresh one",
                )
            if len(self._running) >= self.limits.max_sessions:
                raise msg.ControlError(
                    "limit_reached",
                    f"the service runs {len(self._running)} sessions, its limit (--max-sessions); "
                    "stop one or try again later",
                )
            mine = sum(1 for live in self._running.values() if live.owner == owner)
            if mine >= self.limits.max_sessions_per_client:
                raise msg.ControlError(
                    "limit_reached",
                    f"{'client ' + repr(owner) if owner else 'this client'} runs {mine} sessions, the limit per "
                    "client (--max-sessions-per-client); stop one first",
                )

    def _check_allowed(self, owner: str | None, sensor_id: str) -> None:
        """In a secure deployment, an owner is a game and uses its own sensors (no owner: an admin)."""
        if self.deployment is None or owner is None:
            return
        client = self.deployment.by_name.get(owner)
        if client is None or client.role != "game":
            raise msg.ControlError("forbidden", f"{owner!r} is not a game of this deployment: it cannot start sessions")
        if sensor_id not in client.sensors:
            raise msg.ControlError(
                "forbidden", f"sensor {sensor_id!r} is not one of {owner!r}'s ({', '.join(client.sensors) or 'none'})"
            )

    @staticmethod
    def _check_ids(request: msg.StartRequest, owner: str | None) -> str:
        try:
            if request.session_id is not None:
                keys.check_id(request.session_id, "session_id")
            sensor_id = keys.check_id(request.sensor_id, "sensor_id")
        except ValueError as exc:
            raise msg.ControlError("bad_request", str(exc)) from None
        if owner and request.session_id is not None and not request.session_id.startswith(f"{owner}."):
            raise msg.ControlError(
                "bad_request", f"session_id {request.session_id!r} must start with {owner + '.'!r}, its owner's name"
            )
        return sensor_id

    def stop_session(self, session_id: str, owner: str | None = None) -> msg.SummaryMessage:
        """Finish a running session (or return a finished one's summary); ControlError if unknown.

        owner: who asks (None: no owner, i.e. anyone on an open service, an admin on a secure one); another
        owner's session is unknown to it, so that a client cannot tell which ids exist.
        """
        with self._lock:
            live = self._running.get(session_id)
            finished = self._finished.get(session_id)
        unknown = msg.ControlError("unknown_session", f"no session {session_id!r} of yours on this service")
        if live is not None:
            if owner is not None and live.owner != owner:
                raise unknown
            with live.lock:
                return self.finalise(live, reason="stopped")
        if finished is not None:
            if owner is not None and finished[0] != owner:
                raise unknown
            return msg.SummaryMessage.model_validate_json(finished[1])
        raise unknown

    def sessions(self) -> list[str]:
        with self._lock:
            return list(self._running)

    def holds(self, session_id: str) -> bool:
        """Whether this worker runs the session or has finished it (and still answers its summary)."""
        with self._lock:
            return session_id in self._running or session_id in self._finished

    def close(self, drain_s: float = 0.5, hand_over: bool = False) -> list[msg.SummaryMessage]:
        """Stop taking frames, let queued ones through (up to drain_s), finish every session, leave. Idempotent.

        hand_over: if other workers are alive, leave the running sessions to them instead of finishing
        them (a worker stopped for maintenance or an upgrade): this worker's token goes and the others
        take the sessions over as after a crash (cluster.py), each from its last checkpoint, made at its
        last repetition's end (a checkpoint made now, in the middle of a repetition, would cut that
        repetition in two: the taker counts afresh from the checkpoint); the frames since come from the
        sensors' caches. Returns the summaries of the sessions finished here (none when all were handed over).

        The sessions' publishers and tokens are left to the Zenoh session's close (undeclaring them one by
        one took ~2 ms a session: 500 sessions made SIGTERM take 5.6 s).
        """
        with self._lock:
            if self._closed:
                return []
            self._closed = True
        self._housekeeping_stop.set()
        self._frames.close(drain_s)
        with self._lock:
            running = list(self._running.values())  # with those a takeover registered meanwhile
        summaries = []
        handing_over = hand_over and any(w != self.worker_id for w in self.cluster.workers)
        if handing_over:
            log.info("%d running sessions left to the other workers", len(running))
        else:
            for live in running:
                with live.lock:
                    summaries.append(self.finalise(live, reason="shutdown", undeclare=False))
        self.cluster.close()  # after the sessions' last checkpoints: no survivor takes a finished one over
        for queryable in self._queryables:
            queryable.undeclare()
        self._control.shutdown()
        self._handover.shutdown()
        return summaries

    # ------------------------------------------------------------------------------- takeover

    def _on_orphans(self, from_worker: str, records: list[dict[str, Any]]) -> None:
        """A dead worker's sessions that the placement gives this one: resumed on the control thread."""
        self._control.submit(lambda: self.take_over(from_worker, records))

    def take_over(self, from_worker: str, records: list[dict[str, Any]]) -> list[str]:
        """Resume each checkpointed session here (resume.py); a `session_moved` event, then its status."""
        taken = []
        for record in records:
            session_id = str(record.get("session_id"))
            with self._lock:
                if self._closed or session_id in self._running:
                    continue
            try:
                session, counted_until = resumed_session(record)
                sensor_id = keys.check_id(record.get("sensor_id"), "sensor_id")
            except ValueError as exc:
                log.error("session %s of worker %s cannot be resumed: %s", session_id, from_worker, exc)
                continue
            resume = record["resume"]
            request = {"overrides": resume.get("overrides") or {}, "height_m": resume.get("height_m")}
            publishers, token = declare_outputs(self.zsession, session_id)
            owner = record.get("owner") if isinstance(record.get("owner"), str) else None
            live = Live(
                session=session,
                sensor_id=sensor_id,
                owner=owner,
                publishers=publishers,
                token=token,
                request=request,
                counted_after_sensor_t=counted_until,
                sensor_t=counted_until,
            )
            moved = msg.SessionMoved(
                t=session.status().t if session.status().t is not None else resume.get("t"),
                from_worker=from_worker,
                to_worker=self.worker_id,
                reps_kept=len(session.prior.reps),
            )
            with live.lock:  # its first frames wait until the game has heard that it moved
                self._register(live, check=False, history=True)
                live.send_event(self, moved)
                live.publish_status(self, force=True)
                self.checkpoint(live)
            taken.append(session_id)
            log.warning(
                "session %s of worker %s taken over: %d repetitions kept, frames after sensor time %s",
                session_id, from_worker, len(session.prior.reps), counted_until,
            )  # fmt: skip
        return taken

    # -------------------------------------------------------------------------------- frames in

    def _on_frame(self, sensor_id: str, frame: bytes) -> None:
        """A frame from the sensor's subscription (its frame thread): through each of its sessions."""
        if self._rate_limit is not None and not self._rate_limit.allow(sensor_id, time.monotonic()):
            self._drop(sensor_id)  # before the lock: a flood costs a bucket check a frame
            return
        with self._lock:
            targets = self._by_sensor.get(sensor_id)
            if not targets:
                return
            targets = list(targets)
        self.frames_in += 1
        for live in targets:
            try:
                with live.lock:
                    live.process(self, frame)
            except Exception:  # a bug must not silence the session's other frames, nor other sessions
                log.exception("session %s: frame processing failed", live.session_id)

    def _drop(self, sensor_id: str) -> None:
        """A frame beyond the sensor's rate: counted in each of its sessions' errors, logged once a second."""
        targets = list(self._by_sensor.get(sensor_id, ()))  # a copy under the GIL: others change it under the lock
        if not targets:
            return
        for live in targets:
            live.dropped += 1
        now = time.monotonic()
        if now - self._dropped_logged.get(sensor_id, -float("inf")) >= 1.0:
            self._dropped_logged[sensor_id] = now
            log.warning(
                "sensor %s sends faster than %.0f frames/s: frames dropped (%d so far in session %s)",
                sensor_id, self.limits.max_frame_rate_hz, targets[0].dropped, targets[0].session_id,
            )  # fmt: skip

    def log_rejected(self, sensor_id: str, reason: str) -> None:
        now = time.monotonic()
        if now - self._rejected_logged.get(sensor_id, -float("inf")) >= 1.0:  # at most one line a second
            self._rejected_logged[sensor_id] = now
            log.warning("sensor %s: frame rejected: %s", sensor_id, reason)

    # ---------------------------------------------------------------------------- results out

    def send(self, send: Callable[[Any], None], payload: Any) -> None:
        """Publish on the calling thread (a put costs ~20 µs of it; with the GIL let go in its system calls)."""
        started = time.perf_counter()
        try:
            send(payload)
        except Exception:  # a closed link or an undeclared publisher must not stop the others' results
            log.exception("publishing a result failed")
        if time.perf_counter() - started > SLOW_PUT_S:
            self.slow_puts += 1

    def checkpoint(self, live: Live) -> None:
        """The summary so far into the checkpoints, and to the other workers (caller holds live.lock)."""
        summary = msg.encode(live.summary_message())
        resume = resume_fields(live.request, live.session, live.sensor_t)
        line = log_record(summary, **live.service_fields(), worker=self.worker_id, **resume)
        self._session_log.checkpoint(live.session_id, line)
        self.cluster.publish_checkpoint(live.session_id, line)

    def finalise(self, live: Live, reason: str, undeclare: bool = True) -> msg.SummaryMessage:
        """Finish `live` (caller holds live.lock): final status and summary out, log, forget. Idempotent."""
        if live.finished:
            with self._lock:
                return msg.SummaryMessage.model_validate_json(self._finished[live.session_id][1])
        live.session.finish()
        live.finished = True
        summary = live.summary_message()
        live.publish_status(self, force=True)
        payload = msg.encode(summary)
        summary_key = keys.session_key(keys.SESSION_SUMMARY, live.session_id)
        self.send(lambda p: self.zsession.put(summary_key, p, encoding=JSON, congestion_control=DROP), payload)
        fields = live.service_fields()
        line = log_record(payload, **fields, ended=reason, finished_at=now_iso(), worker=self.worker_id)
        self._session_log.finished(live.session_id, line)
        self.cluster.publish_checkpoint(live.session_id, line)  # state finished: nobody takes it over
        with self._lock:
            self._running.pop(live.session_id, None)
            siblings = self._by_sensor.get(live.sensor_id, [])
            if live in siblings:
                siblings.remove(live)
            last_of_sensor = not siblings
            if last_of_sensor:
                self._by_sensor.pop(live.sensor_id, None)
                if self._rate_limit is not None:
                    self._rate_limit.forget(live.sensor_id)
            self._finished[live.session_id] = (live.owner, payload)
            while len(self._finished) > FINISHED_KEPT:
                self._finished.popitem(last=False)
            self._ended_since_trim += 1
        if last_of_sensor and undeclare:
            self._frames.remove_sensor(live.sensor_id)
        # After everything the session published (puts are synchronous): a stop reply never overtakes it.
        if undeclare:
            live.undeclare()
        log.info("session %s finished (%s): %d reps counted", live.session_id, reason, summary.counted)
        return summary

    def _load(self) -> dict[str, Any]:
        with self._lock:
            sessions = len(self._running)
        info = msg.WorkerMessage(
            worker_id=self.worker_id,
            host=socket.gethostname(),
            pid=os.getpid(),
            sessions=sessions,
            sensors=self._frames.sensors,
            max_sessions=self.limits.max_sessions,
            frames=self.frames_in,
            cpu_s=round(time.process_time(), 3),
            started_at=self._started_at,
        )
        return info.model_dump(mode="json", by_alias=True)

    # ------------------------------------------------------------------------------ housekeeping

    def _housekeeping(self) -> None:
        """Every HOUSEKEEPING_S: finish sessions idle beyond the limit; give freed memory back."""
        while not self._housekeeping_stop.wait(HOUSEKEEPING_S):
            try:
                self._expire_idle(time.monotonic())
                with self._lock:
                    trim, self._ended_since_trim = self._ended_since_trim > 0 and not self._running, 0
                if trim:  # only when no session runs: a trim walks the heap (~ms), never beside live frames
                    return_freed_memory()
            except Exception:  # housekeeping must outlive a bug in one round
                log.exception("housekeeping failed")

    def _expire_idle(self, now: float) -> None:
        timeout = self.limits.idle_timeout_s
        if timeout is None:
            return
        with self._lock:
            idle = [live for live in self._running.values() if now - live.last_frame_at > timeout]
        for live in idle:
            with live.lock:
                if not live.finished:
                    log.warning("session %s had no frame for %.0f s: finished", live.session_id, timeout)
                    self.finalise(live, reason="idle")

    # ---------------------------------------------------------------------------------- queries

    def summaries(self, asked: zenoh.KeyExpr) -> list[tuple[str, bytes]]:
        """(key, summary JSON) of this worker's sessions, running and finished, whose summary key `asked` matches."""
        with self._lock:
            running = list(self._running.values())
            finished = list(self._finished.items())
        out, answered = [], set()
        for live in running:
            key = keys.session_key(keys.SESSION_SUMMARY, live.session_id)
            if asked.intersects(zenoh.KeyExpr(key)):
                with live.lock:
                    if live.finished:
                        summary = self._finished[live.session_id][1]
                    else:
                        summary = msg.encode(live.summary_message())
                out.append((key, summary))
                answered.add(live.session_id)
        for session_id, (_, summary) in finished:
            key = keys.session_key(keys.SESSION_SUMMARY, session_id)
            if session_id not in answered and asked.intersects(zenoh.KeyExpr(key)):
                out.append((key, summary))
        return out
