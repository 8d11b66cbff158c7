"""The node's worker thread (a mixin of `RotorDynamicsNode`): it takes the coalesced inputs from the
inbox, answers them through the Pipeline (first stage, then full), fills the boundary cache for the
library in the background and yields to new inputs. The node's executor thread only receives and
publishes; docs/node.md, "Threads, coalescing, caches"."""
from __future__ import annotations

import threading
import time
import traceback

from ..numerics.limits import cap_text
from ..pipeline import BoundaryInterrupted, Pipeline
from ..pipeline.work import Cancelled

__all__ = ["WorkerHost"]


class WorkerHost:
    """Mixin of the node (which provides inbox, pipeline, tool, model, _lock, _store, the publishing and
    recording methods, and the guard's _check_tool, _job_began, _job_ended)."""

    def _work(self) -> None:
        while True:
            job = self.inbox.take(block=not self._to_warm)
            # closing, or a lifecycle cleanup and configure started another worker meanwhile
            if job is None or self._closing or self._worker is not threading.current_thread():
                return
            tool = None
            try:
                if "prepare" in job:  # likely needed next: first in the background queue
                    self._warm_first(job.pop("prepare"), after_resume=True)
                if job:
                    self._job_began(next((k for k in ("config", "tool", "speed") if k in job), "start"),
                                    job.get("tool"), job.get("config"))
                    self._handle(job)
                elif self._to_warm:  # idle: fill the boundary cache for the next library tool
                    if self._prepare_holders():
                        continue
                    tool = self._to_warm.pop(0)
                    self._job_began("warm", tool)
                    self._answering = self._speed
                    try:
                        self._check_tool(tool, f"tool {tool.id}")  # what a ToolChange would be refused
                        self.pipeline.answering(tool, should_stop=self._should_stop)  # ZOA and SD
                    except BoundaryInterrupted:  # an input arrived: answer it, then carry on here
                        self.abandoned += 1
                        self._warm_first(tool)
                        continue
                    except ValueError as exc:  # e.g. this tool cannot take the set radial depth
                        self.get_logger().warning(cap_text(f"tool {tool.id} not precomputed: {exc}"))
                    if self._resume is not None and self._resume[0] == tool and tool == self.tool:
                        self._resume = None  # the active tool's full answer, which it yielded on
                        self._compute_and_publish({}, self.pipeline, tool, True, self._fast_seq)
            except Cancelled:  # a newer input made it useless: its inputs wait again unless overwritten
                self.abandoned += 1
                if job:
                    self._requeue(job)
                elif tool is not None:
                    self._to_warm.insert(0, tool)
            except Exception as exc:  # never let the worker die: report and keep the last good state
                if self._closing:
                    return
                self._report_error(f"{type(exc).__name__}: {exc}")
                self.get_logger().debug(traceback.format_exc())
            finally:
                self._job_ended()
                self.inbox.done()

    def _prepare_holders(self) -> bool:
        """Once per pipeline and answered speed, before any background boundary: cache each library
        holder's free end at that speed (Pipeline.prepare_speed, ~40 ms a holder), so that a first
        answer to a change onto any holder couples the cutter alone. True if it ran."""
        pipeline, speed = self.pipeline, self._speed
        if speed is None or pipeline.speed_prepared(speed):
            return False
        self._job_began("warm", None)
        try:
            pipeline.prepare_speed(speed, should_stop=self._should_stop)
        except BoundaryInterrupted:  # an input came first: again when next idle at that speed
            pass
        except ValueError as exc:  # not expected (the model loaded); never stop the warming for it
            self.get_logger().warning(cap_text(f"holder ends at {speed:g} rpm not precomputed: {exc}"))
        return True

    def _warm_first(self, tool, after_resume: bool = False) -> None:
        """Put `tool` first in the background queue (after the active tool waiting for its full answer)."""
        self._to_warm = [t for t in self._to_warm if t != tool]
        at = 1 if after_resume and self._resume is not None and self._to_warm[:1] == [self._resume[0]] else 0
        self._to_warm.insert(at, tool)

    def idle(self) -> bool:
        """True when no input is pending, nothing is being computed and the library is precomputed."""
        return self.inbox.idle() and not self._to_warm

    def _handle(self, job: dict) -> None:
        seq = self._fast_seq
        force = False
        pipeline, tool = self.pipeline, self.tool
        if "config" in job:
            model, model_file, settings, new_tool = job["config"]
            keep = model is self.model and (settings.frequency_step_hz, settings.frequency_max_hz, settings.method) == (
                pipeline.settings.frequency_step_hz, pipeline.settings.frequency_max_hz, pipeline.settings.method)
            pipeline = Pipeline(model, settings, assembly=pipeline.assembly if keep else None, store=self._store)
            pipeline.should_stop = self._should_abandon
            tool = new_tool or (model.tool(tool.id) if model is not self.model else tool)
            force = True
            with self._lock:  # from now on every output comes from the new pipeline, or none if it fails
                self._switching = True
                self._record_config(time.time_ns(), model, model_file, settings)
        try:
            self._compute_and_publish(job, pipeline, tool, force, seq)
        except BaseException:
            if "config" in job:  # the change did not take effect: the previous configuration holds again
                with self._lock:
                    self._switching = False
                    self._record_config(time.time_ns())
            raise

    def _compute_and_publish(self, job, pipeline, tool, force, seq) -> None:
        if "tool" in job:
            tool, force = job["tool"], True
        speed = job.get("speed", self._speed)
        self._job_tool(tool)
        self._answering = speed
        self.state = "computing"
        if speed is None:  # nothing to answer yet: compute this tool's lobes and publish them
            try:
                zoa, chosen, problem = pipeline.answering(tool, should_stop=self._should_stop)
            except BoundaryInterrupted:  # an input arrived: the lobes follow in the background
                self._yielded(pipeline, tool, job, None)
                return
            self._accept(pipeline, tool, job)
            if problem:
                self._report_error(problem)
            self._publish_lobes(tool, zoa if chosen is None else chosen, pipeline.cutting_conditions(tool),
                                pipeline.settings)
            self.state = "waiting for spindle_speed"
            self.publish_diagnostics()
            return
        last = self.last_result
        if (not force and last is not None and last.tool_id == tool.id
                and abs(speed - last.speed_rpm) <= pipeline.settings.speed_tolerance_rpm):
            self.reused += 1
            self.state = "ok"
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
                self._publish_recommendation(rec, tool, pipeline.settings, stage)

        try:
            result = pipeline.compute(speed, tool, on_recommendation=on_recommendation, should_stop=self._should_stop,
                                      prepare_holders=True)
        except BoundaryInterrupted:  # the first answer is out; the full one follows in the background
            self._yielded(pipeline, tool, job, speed)
            return
        if self._resume is not None and self._resume[0] == tool:
            self._resume = None  # answered in full here
        self._accept(pipeline, tool, job)
        self._speed = speed
        self._publish_result(result, tool, pipeline.settings)

    def _yielded(self, pipeline, tool, job, speed) -> None:
        """The boundary of the active tool yielded to a new input: commit the change (its first answer
        is published), and finish that boundary first in the background, then its full answer."""
        self.abandoned += 1  # for now: a newer input came first (diagnostics 'abandoned')
        self._accept(pipeline, tool, job)
        self._speed = speed
        self._resume = (tool, speed)
        self._warm_first(tool)

    def _accept(self, pipeline, tool, job) -> None:
        """Commit a config/tool change only once it computed, so a bad one leaves the last good state."""
        if "config" in job:
            self.model, self.model_file = job["config"][0], job["config"][1]
        if pipeline is not self.pipeline:  # new settings or model: warm the library again
            self._to_warm = [t for t in pipeline.model.tools if t != tool]
        with self._lock:
            self.pipeline, self.tool = pipeline, tool
            self._switching = False
