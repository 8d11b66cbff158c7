"""The node's worker (docs/node.md, "Threads, coalescing, caches"): the object that answers the node's
inputs. It owns the latest-wins inbox they wait in, the thread that takes them, the configuration in
force (model, model file, pipeline, tool), the library's background precomputation and what the
diagnostics count of it. The node (ros/node.py) only receives, checks and records inputs, hands them
over (`put`, `put_speed`), and gives the worker its publishing and reporting callbacks
(`WorkerOutputs`).

Threads. The executor thread calls `put`, `put_speed`, `answer_from_caches`, `idle`, `busy` and reads
the configuration in force; everything else runs on the worker's thread. The configuration and the
fast-path bookkeeping are written under the node's output lock (`lock`, given), the same one the
node publishes under, so an output and a switch to new settings never interleave.

Two ways a computation stops early, named apart:
- `should_yield` (polled by Pipeline.boundary and its FRFs: their should_yield argument): a new input
  needs an answer; the boundary raises BoundaryInterrupted, the input is answered, and the boundary is
  taken up again first in the background;
- `should_abandon` (Pipeline.should_abandon): the running computation is no longer wanted (closing, or a
  newer tool or configuration waits); Pipeline raises Cancelled and the job's inputs wait again unless
  newer ones replaced them.
"""
from __future__ import annotations

import math
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Callable

from ..numerics.limits import cap_text
from ..pipeline import BoundaryInterrupted, Pipeline
from ..pipeline.answers import CHATTER_HEARD
from ..pipeline.work import Cancelled
from .guard import check_tool

__all__ = ["CHATTER_SPEED_MATCH", "Worker", "WorkerOutputs"]

# A chatter event answers the recommendation in force only if it was heard at its speed: within the
# speed tolerance or this share of it (the detector restarts on a change above 0.2 %, so an event at
# another speed is an old one, heard before the spindle moved).
CHATTER_SPEED_MATCH = 0.005


@dataclass(frozen=True)
class WorkerOutputs:
    """What the worker publishes and reports through (the node's methods).

    recommendation(rec, tool, settings, stage="full"): publish a CuttingRecommendation (takes the lock);
    recommendation_locked(...): the same, the caller holding the lock;
    result(result, tool, settings): the FRF and the lobes of a PipelineResult, then /diagnostics;
    lobes(tool, lobes, cutting, settings): the lobes (unless the same ones are out);
    diagnostics(): /diagnostics now;
    error(text): count, log and report a problem;
    state(text): the pipeline status' state ("computing", "ok", ...);
    record_config(log_time_ns, model, model_file, settings): record the configuration in force from
    then on (the caller holding the lock);
    logger: the node's logger (warning, debug)."""

    recommendation: Callable
    recommendation_locked: Callable
    result: Callable
    lobes: Callable
    diagnostics: Callable
    error: Callable
    state: Callable
    record_config: Callable
    logger: object


class Worker:
    """Answers the node's inputs on its own thread (see the module docstring).

    model, model_file, pipeline, tool: the configuration in force to start with (checked); store: the
    BoundaryStore new pipelines share; inbox: a ros/inbox.LatestInbox (the lifecycle node's starts
    paused); lock: the node's output lock; outputs: WorkerOutputs; budget_s(): compute_budget_s now [s].
    """

    def __init__(self, model, model_file, pipeline, tool, *, store, inbox, lock, outputs: WorkerOutputs,
                 budget_s: Callable[[], float]):
        # the configuration in force, committed together under `lock` (_accept)
        self.model, self.model_file, self.pipeline, self.tool = model, model_file, pipeline, tool
        self.inbox = inbox
        self._store = store
        self._lock = lock
        self._out = outputs
        self._budget_s = budget_s
        self.wanted_speed = None  # the latest valid speed received (executor thread)
        self.speed = None  # the speed of the last answer
        self.last_result = None  # the PipelineResult published last
        self._answering = None  # the speed the current computation answers
        self._resume = None  # (tool, speed) whose full answer waits for a boundary it yielded on
        self._switching = False  # a new pipeline (settings/model) is being put in force
        self._fast_key, self._fast_seq = None, 0  # tool changes answered on the executor thread
        # The initial tool's lobes first (published at once), then every other library tool when idle.
        self.to_warm = [t for t in model.tools if t != tool]
        self.job = None  # (started monotonic s, what, tool, config) of the current job
        self.abandoned = 0  # computations given up for a newer input, or yielded to one
        self.over_budget = 0  # jobs that ran past compute_budget_s
        self.reused = 0  # speeds answered by the last result (within speed_tolerance_rpm)
        self.last_recommendation = None  # (tool, Recommendation) of the model, published last
        self.chatter_answers = 0  # recommendations published in answer to chatter heard
        self.last_chatter = ""  # what the last chatter event led to
        self._chatter_key = None  # (tool, speed, harmonic) answered last: not published again
        self.stopping = False  # close() or stop(): the thread ends, a computation stops at its next check
        self._thread = None
        pipeline.should_abandon = self.should_abandon

    # ------------------------------------------------------------------------------ the node's side
    def start(self) -> None:
        """Start the thread; its first job publishes the initial tool's lobes."""
        self.inbox.put("warm", True)
        self._thread = threading.Thread(target=self._work, name="rotor_dynamics_pipeline", daemon=True)
        self._thread.start()

    def put(self, kind: str, value) -> None:
        """Hand over an input: "tool" or "prepare" (a Tool), "config" ((model, model_file, settings,
        tool or None)), "chatter" ((tool id, chatter frequency Hz, speed heard rev/min): a checked
        chatter event, answered after any other input of the same job)."""
        self.inbox.put(kind, value)

    def put_speed(self, speed: float) -> None:
        """Hand over a checked spindle speed [rev/min]."""
        self.wanted_speed = speed
        self.inbox.put("speed", speed)

    def answer_from_caches(self, tool) -> bool:
        """Publish the recommendation for a tool change from the caches, on the caller's (executor)
        thread, without waiting for the worker (which may be busy with an FRF). Only when the answer
        needs no computation: speed inside the range and the tool's boundary precomputed. The worker
        then publishes the FRF and skips the recommendation it would repeat. True if it published."""
        speed, pipeline = self.wanted_speed, self.pipeline
        if speed is None or self.inbox.has("config"):
            return False
        rec = pipeline.cached_recommendation(speed, tool)
        if rec is None:
            return False
        with self._lock:
            # Not once the worker has put new settings in force: the recorded configuration must hold
            # for every output logged after it (replay --mode verify relies on it).
            if pipeline is not self.pipeline or self._switching:
                return False
            self._fast_key = (tool, speed)
            self._fast_seq += 1
            self._out.recommendation_locked(rec, tool, pipeline.settings)
            self.last_recommendation, self._chatter_key = (tool, rec), None
        if rec.problem:
            self._out.error(rec.problem)
        return True

    def idle(self) -> bool:
        """True when no input is pending, nothing is being computed and the library is precomputed."""
        return self.inbox.idle() and not self.to_warm

    def busy(self):
        """(seconds busy, what) while the current job runs past compute_budget_s, else None."""
        job = self.job
        if job is None:
            return None
        busy = time.monotonic() - job[0]
        return (busy, job[1]) if busy > self._budget_s() else None

    def stop(self) -> None:
        """The thread ends, and a running computation stops at its next check. Takes no lock (a signal
        handler may call it while a thread holds one)."""
        self.stopping = True

    def close(self, timeout: float) -> None:
        """No new job; the one in hand may finish (and publish) within `timeout` s, then stops."""
        self.inbox.close()
        if self._thread is not None:
            self._thread.join(timeout=timeout)
        self.stop()

    # ------------------------------------------------------------------------------ the two stops
    def should_yield(self) -> bool:
        """A long boundary computation yields to an input that needs a new answer: a tool change, a
        configuration change, or a speed beyond the tolerance of the one being answered (a CNC that
        repeats the same speed does not hold it up). A prepared tool only reorders the queue. Closing
        stops it too."""
        if self.stopping or self.inbox.has("tool") or self.inbox.has("config") or self.inbox.closed():
            return True
        want, at = self.wanted_speed, self._answering
        return self.inbox.has("speed") and want is not None and (
            at is None or abs(want - at) > self.pipeline.settings.speed_tolerance_rpm)

    def should_abandon(self) -> bool:
        """True when the running computation is no longer wanted: closing, or a newer tool or
        configuration than the one being computed is waiting. Called by Pipeline between FRFs (and inside
        a boundary's), which then raises Cancelled; equal repeats do not count, so a CNC that resends its
        tool change cannot starve the computation. A library precomputation is never abandoned here: it
        yields to a new input instead (`should_yield`) and is taken up again."""
        if self.stopping:
            return True
        job = self.job
        if job is None:
            return False
        _, what, tool, config = job
        if what == "warm":
            return False
        pending_tool = self.inbox.peek("tool")
        if pending_tool is not None and pending_tool != tool:
            return True
        pending_config = self.inbox.peek("config")
        if pending_config is None:
            return False
        return config is None or not (pending_config[0] is config[0] and pending_config[2] == config[2]
                                      and pending_config[3] == config[3])

    # ------------------------------------------------------------------------------ the thread
    def _work(self) -> None:
        while True:
            job = self.inbox.take(block=not self.to_warm)
            if job is None or self.stopping:
                return
            tool = None
            chatter = job.pop("chatter", None)
            try:
                if "prepare" in job:  # likely needed next: first in the background queue
                    self._warm_first(job.pop("prepare"), after_resume=True)
                if job:
                    self._job_began(next((k for k in ("config", "tool", "speed") if k in job), "start"),
                                    job.get("tool"), job.get("config"))
                    self._handle(job)
                elif chatter is None and self.to_warm:  # idle: fill the boundary cache for the next library tool
                    if self._prepare_holders():
                        continue
                    tool = self.to_warm.pop(0)
                    self._job_began("warm", tool)
                    self._answering = self.speed
                    try:
                        check_tool(tool, self.pipeline, f"tool {tool.id}")  # what a ToolChange would be refused
                        self.pipeline.answering(tool, should_yield=self.should_yield)  # ZOA and SD
                    except BoundaryInterrupted:  # an input arrived: answer it, then carry on here
                        self.abandoned += 1
                        self._warm_first(tool)
                        continue
                    except ValueError as exc:  # e.g. this tool cannot take the set radial depth
                        self._out.logger.warning(cap_text(f"tool {tool.id} not precomputed: {exc}"))
                    if self._resume is not None and self._resume[0] == tool and tool == self.tool:
                        self._resume = None  # the active tool's full answer, which it yielded on
                        self._compute_and_publish({}, self.pipeline, tool, True, self._fast_seq)
                if chatter is not None:
                    self._answer_chatter(*chatter)
            except Cancelled:  # a newer input made it useless: its inputs wait again unless overwritten
                self.abandoned += 1
                if job:
                    self._requeue(job)
                elif tool is not None:
                    self.to_warm.insert(0, tool)
            except Exception as exc:  # never let the worker die: report and keep the last good state
                if self.stopping:
                    return
                self._out.error(f"{type(exc).__name__}: {exc}")
                self._out.logger.debug(traceback.format_exc())
            finally:
                self._job_ended()
                self.inbox.done()

    def _job_began(self, what: str, tool=None, config=None) -> None:
        self.job = (time.monotonic(), what, tool, config)

    def _job_tool(self, tool) -> None:
        """The tool the current job turned out to compute for (known once the job is resolved)."""
        job = self.job
        if job is not None:
            self.job = (job[0], job[1], tool, job[3])

    def _job_ended(self) -> None:
        job, self.job = self.job, None
        if job is not None and time.monotonic() - job[0] > self._budget_s():
            self.over_budget += 1

    def _requeue(self, job: dict) -> None:
        """Put an abandoned job's inputs back unless newer ones of the same kind are waiting."""
        for kind, value in job.items():
            if not self.inbox.has(kind):
                self.inbox.put(kind, value, count=False)

    def _prepare_holders(self) -> bool:
        """Once per pipeline and answered speed, before any background boundary: cache each library
        holder's free end at that speed (Pipeline.prepare_speed, ~40 ms a holder), so that a first
        answer to a change onto any holder couples the cutter alone. True if it ran."""
        pipeline, speed = self.pipeline, self.speed
        if speed is None or pipeline.speed_prepared(speed):
            return False
        self._job_began("warm", None)
        try:
            pipeline.prepare_speed(speed, should_yield=self.should_yield)
        except BoundaryInterrupted:  # an input came first: again when next idle at that speed
            pass
        except ValueError as exc:  # not expected (the model loaded); never stop the warming for it
            self._out.logger.warning(cap_text(f"holder ends at {speed:g} rpm not precomputed: {exc}"))
        return True

    def _warm_first(self, tool, after_resume: bool = False) -> None:
        """Put `tool` first in the background queue (after the active tool waiting for its full answer)."""
        self.to_warm = [t for t in self.to_warm if t != tool]
        at = 1 if after_resume and self._resume is not None and self.to_warm[:1] == [self._resume[0]] else 0
        self.to_warm.insert(at, tool)

    def _handle(self, job: dict) -> None:
        seq = self._fast_seq
        force = False
        pipeline, tool = self.pipeline, self.tool
        if "config" in job:
            model, model_file, settings, new_tool = job["config"]
            keep = model is self.model and (settings.frequency_step_hz, settings.frequency_max_hz, settings.method) == (
                pipeline.settings.frequency_step_hz, pipeline.settings.frequency_max_hz, pipeline.settings.method)
            pipeline = Pipeline(model, settings, assembly=pipeline.assembly if keep else None, store=self._store)
            pipeline.should_abandon = self.should_abandon
            tool = new_tool or (model.tool(tool.id) if model is not self.model else tool)
            force = True
            with self._lock:  # from now on every output comes from the new pipeline, or none if it fails
                self._switching = True
                self._out.record_config(time.time_ns(), model, model_file, settings)
        try:
            self._compute_and_publish(job, pipeline, tool, force, seq)
        except BaseException:
            if "config" in job:  # the change did not take effect: the previous configuration holds again
                with self._lock:
                    self._switching = False
                    self._out.record_config(time.time_ns(), self.model, self.model_file, self.pipeline.settings)
            raise

    def _compute_and_publish(self, job, pipeline, tool, force, seq) -> None:
        if "tool" in job:
            tool, force = job["tool"], True
        speed = job.get("speed", self.speed)
        self._job_tool(tool)
        self._answering = speed
        self._out.state("computing")
        if speed is None:  # nothing to answer yet: compute this tool's lobes and publish them
            try:
                zoa, chosen, problem = pipeline.answering(tool, should_yield=self.should_yield)
            except BoundaryInterrupted:  # an input arrived: the lobes follow in the background
                self._yielded(pipeline, tool, job, None)
                return
            self._accept(pipeline, tool, job)
            if problem:
                self._out.error(problem)
            self._out.lobes(tool, zoa if chosen is None else chosen, pipeline.cutting_conditions(tool),
                            pipeline.settings)
            self._out.state("waiting for spindle_speed")
            self._out.diagnostics()
            return
        last = self.last_result
        if (not force and last is not None and last.tool_id == tool.id
                and abs(speed - last.speed_rpm) <= pipeline.settings.speed_tolerance_rpm):
            self.reused += 1
            self._out.state("ok")
            return

        # The recommendation is published as soon as it is known (before the FRF inside the speed range),
        # unless the executor thread already published this very one, or a newer one, for a tool change.
        def on_recommendation(rec, stage="full"):
            with self._lock:
                answered = stage == "full" and "config" not in job and self._fast_key == (tool, speed)
                if answered:
                    self._fast_key = None
                superseded = self._fast_seq != seq
            if not (answered or superseded):
                self._out.recommendation(rec, tool, pipeline.settings, stage)
                self.last_recommendation, self._chatter_key = (tool, rec), None

        try:
            result = pipeline.compute(speed, tool, on_recommendation=on_recommendation, should_yield=self.should_yield,
                                      prepare_holders=True)
        except BoundaryInterrupted:  # the first answer is out; the full one follows in the background
            self._yielded(pipeline, tool, job, speed)
            return
        if self._resume is not None and self._resume[0] == tool:
            self._resume = None  # answered in full here
        self._accept(pipeline, tool, job)
        self.speed = speed
        self.last_result = result  # before the outputs, so that whoever sees them sees it too
        self._out.result(result, tool, pipeline.settings)

    def _answer_chatter(self, tool_id: str, frequency_hz: float, heard_rpm: float) -> None:
        """Chatter at frequency_hz was heard at heard_rpm on tool_id (checked by the node): publish the
        recommendation in force with the speed and depth the answering boundary suggests
        (Pipeline.chatter_answer, limited_by CHATTER_HEARD). Nothing when the event is for another
        tool or speed than the recommendation in force (an old one), or suggests the same harmonic as
        the last answer;
        `last_chatter` says which."""
        pipeline, tool, last = self.pipeline, self.tool, self.last_recommendation
        if tool.id != tool_id or last is None or last[0] != tool:
            self.last_chatter = cap_text(f"chatter event for tool {tool_id!r} ignored: no recommendation in force "
                                         f"for it (tool {tool.id!r})")
            return
        rec = last[1]
        speed = rec.spindle_speed_rpm
        if not (math.isfinite(rec.critical_depth_m) and math.isfinite(speed)):
            self.last_chatter = "chatter event ignored: the recommendation in force has no depth"
            return
        if abs(heard_rpm - speed) > max(pipeline.settings.speed_tolerance_rpm, CHATTER_SPEED_MATCH * speed):
            self.last_chatter = cap_text(f"chatter event at {heard_rpm:.6g} rev/min ignored: the recommendation "
                                         f"in force is for {speed:.6g} rev/min")
            return
        try:
            zoa, chosen, problem = pipeline.answering(tool, should_yield=self.should_yield)
        except BoundaryInterrupted:  # the boundary is still being computed and an input came: the next event
            return
        answer, suggestion = pipeline.chatter_answer(rec, tool, frequency_hz, zoa, chosen)
        repeated, self.last_chatter = self.last_chatter == suggestion.reason, suggestion.reason
        if answer is None:
            if not repeated:  # events come at the detector's rate: say it once, not at 10 Hz
                self._out.error(suggestion.reason)
            return
        # once per harmonic: the detector's frequency moves by a fraction of a hertz from event to event,
        # and the suggested speed with it, by far less than a spindle is set to
        key = (tool, speed, suggestion.harmonic)
        if key == self._chatter_key:
            return
        self._chatter_key = key
        self.chatter_answers += 1
        self._out.logger.info(cap_text(f"{CHATTER_HEARD}: {suggestion.reason}"))
        self._out.recommendation(answer, tool, pipeline.settings)

    def _yielded(self, pipeline, tool, job, speed) -> None:
        """The boundary of the active tool yielded to a new input: commit the change (its first answer
        is published), and finish that boundary first in the background, then its full answer."""
        self.abandoned += 1  # for now: a newer input came first (diagnostics 'abandoned')
        self._accept(pipeline, tool, job)
        self.speed = speed
        self._resume = (tool, speed)
        self._warm_first(tool)

    def _accept(self, pipeline, tool, job) -> None:
        """Commit a config/tool change only once it computed, so a bad one leaves the last good state."""
        model, model_file = (job["config"][0], job["config"][1]) if "config" in job else (self.model, self.model_file)
        if pipeline is not self.pipeline:  # new settings or model: warm the library again
            self.to_warm = [t for t in pipeline.model.tools if t != tool]
        with self._lock:
            self.model, self.model_file, self.pipeline, self.tool = model, model_file, pipeline, tool
            self._switching = False
