"""The managed (lifecycle) variant of the node behind `rotor_dynamics_lifecycle_node`
(docs/node.md, "Managed node"). Same parameters, topics, QoS, services and computation as
`RotorDynamicsNode`, whose steps it runs from the lifecycle transitions:

- construction (unconfigured): the parameters are declared, nothing is loaded or published;
- configure: load and check the model and settings, build the pipeline, compute the initial tool's
  stability boundary (the precomputation; a failure is a FAILURE with the reason in the log, the node
  stays unconfigured), create the topics and services, open the recorder, start the worker, which
  keeps precomputing the other library tools while inactive. Inputs are taken (and recorded) from
  now on, latest-wins, but not acted on. The precomputation runs on the executor thread, inside the
  ~/change_state callback, so it polls a stop check between FRFs (the plain node's computations poll
  the worker's, `Worker.should_abandon`, through Pipeline.should_stop): SIGINT/SIGTERM (`interrupt()`,
  called by the executable's signal handler) or a cleanup or shutdown request that arrives meanwhile
  ends it within an FRF; configure then answers success=false and the node stays unconfigured;
- activate: start publishing: the pending inputs are computed and the present state (lobes, and the
  recommendation and FRF once a speed is known) is published;
- deactivate: stop publishing; the caches (spindle receptances, boundaries) are kept;
- cleanup: stop the worker, close the recorder, destroy the topics and services, drop the pipeline
  and its caches; shutdown (from any state) does the same.
/diagnostics is published while configured, inactive or active, with a `lifecycle_state` value.
"""
from __future__ import annotations

import functools

from diagnostic_msgs.msg import KeyValue
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy._rclpy_pybind11 import RCLError
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from ..pipeline import BoundaryInterrupted
from ..pipeline.work import Cancelled
from .inbox import LatestInbox
from .node import RotorDynamicsNode

# ~/change_state requests that end a configure in progress (by id, or by label as `ros2 lifecycle set` sends)
_ENDING = {Transition.TRANSITION_CLEANUP: "cleanup", Transition.TRANSITION_UNCONFIGURED_SHUTDOWN: "shutdown",
           Transition.TRANSITION_INACTIVE_SHUTDOWN: "shutdown", Transition.TRANSITION_ACTIVE_SHUTDOWN: "shutdown"}


class RotorDynamicsLifecycleNode(RotorDynamicsNode, LifecycleNode):
    """RotorDynamicsNode as a managed node. Construct with an rclpy `context`; drive it through the
    lifecycle services (~/change_state, ~/get_state); call `close()` before `destroy_node()`."""

    _inbox_factory = functools.partial(LatestInbox, paused=True)

    def __init__(self, node_name: str = "rotor_dynamics_node", **kwargs):
        self._active = False
        self._lifecycle = "unconfigured"
        self._created = None  # the entities configure created: (publishers, subscriptions, services, timers)
        self._interrupted = False  # SIGINT/SIGTERM came (interrupt()): a configure in progress ends
        self._ending = []  # (request, header, kind) of cleanup/shutdown requests taken during a configure
        # MRO: RotorDynamicsNode.__init__ -> LifecycleNode.__init__ (Node + the lifecycle services); the
        # parameters are declared, and configuring and starting is left to the transitions.
        super().__init__(node_name, configure=False, **kwargs)
        if hasattr(self, "_service_change_state"):  # (absent with enable_communication_interface=False)
            self._service_change_state.callback = _refusing_invalid(self._service_change_state.callback)

    # ------------------------------------------------------------------------------ transitions
    def interrupt(self) -> None:
        """From a signal handler (cli/node.py's run, on SIGINT/SIGTERM): a configure in progress stops
        at its next check, and so does the worker's computation. Takes no lock (the handler may run
        while this thread holds one)."""
        self._interrupted = True
        self._closing = True  # what close() sets: nothing is published after it
        worker = self.worker
        if worker is not None:
            worker.stop()  # its computation stops at its next check (Pipeline.should_stop)

    def _configure_stopped(self) -> bool:
        """The precomputation's stop check: interrupted, closing, or a cleanup/shutdown request waits."""
        return self._interrupted or self._closing or self._take_ending_requests()

    def on_configure(self, state) -> TransitionCallbackReturn:
        before = self._entities()
        try:
            if self._interrupted:
                raise Cancelled("interrupted")
            self._configure()
            # checks the settings against the tool, fills the cache; stops when _configure_stopped()
            self.pipeline.answering(self.tool, should_stop=self._configure_stopped)  # ZOA, and SD where wanted
            if self._configure_stopped():
                raise Cancelled("stopped")
            self._start()
        except (Cancelled, BoundaryInterrupted):
            why = ", ".join(sorted({kind for _, _, kind in self._ending})) or "SIGINT/SIGTERM"
            self.get_logger().warning(f"configure stopped ({why} requested): unconfigured")
            self._created = self._since(before)
            self._teardown()
            self._answer_ending_requests()
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:  # ModelError, a bad setting, a tool that cannot take the radial depth
            self.get_logger().error(f"configure failed: {type(exc).__name__}: {exc}")
            self._created = self._since(before)
            self._teardown()
            return TransitionCallbackReturn.FAILURE
        self._created = self._since(before)
        self._lifecycle = "inactive"
        self.get_logger().info(f"configured: model {self.model_file}, tool {self.tool.id}")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        with self._lock:
            self._active = True
            self._published_lobes_key = None  # publish the lobes again, whatever was dropped while inactive
        # Force one computation so the present state goes out, unless a newer tool or setting waits.
        inbox = self.worker.inbox
        if not (inbox.has("tool") or inbox.has("config")):
            self.worker.put("tool", self.tool)
        inbox.resume()
        self._lifecycle = "active"
        self.publish_diagnostics()
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self.worker.inbox.pause()  # the worker finishes what it holds; its outputs are dropped below
        with self._lock:
            self._active = False
        self._lifecycle = "inactive"
        self.publish_diagnostics()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        self._teardown()
        self._lifecycle = "finalized"
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state) -> TransitionCallbackReturn:
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def _take_ending_requests(self) -> bool:
        """Take the ~/change_state requests waiting while configure runs (the executor cannot: it is
        inside this callback): a cleanup or shutdown is kept, to end the configure and be answered
        after it; any other transition is invalid while configuring and answered success=false now."""
        srv = getattr(self, "_service_change_state", None)
        while srv is not None:
            with srv.handle:
                request, header = srv.handle.service_take_request(srv.srv_type.Request) or (None, None)
            if request is None:
                break
            t = request.transition
            kind = _ENDING.get(t.id) if not t.label else {"cleanup": "cleanup", "shutdown": "shutdown"}.get(t.label)
            if kind is None:
                srv.send_response(ChangeState.Response(success=False), header)
            else:
                self._ending.append((request, header, kind))
        return bool(self._ending)

    def _answer_ending_requests(self) -> None:
        """After a configure stopped by cleanup/shutdown requests (the node is unconfigured again): a
        cleanup answers success (unconfigured is where it leads); a shutdown is carried out, from a
        timer, once this transition has ended."""
        ending, self._ending = self._ending, []
        if not ending:
            return
        srv = self._service_change_state
        for _, header, kind in ending:
            if kind == "cleanup":
                srv.send_response(ChangeState.Response(success=True), header)
        shutdowns = [header for _, header, kind in ending if kind == "shutdown"]
        if shutdowns:
            def shut_down():
                self.destroy_timer(timer)
                try:
                    ok = self.trigger_shutdown() == TransitionCallbackReturn.SUCCESS
                except RCLError:
                    ok = False
                for header in shutdowns:
                    srv.send_response(ChangeState.Response(success=ok), header)

            timer = self.create_timer(0.0, shut_down)

    # ------------------------------------------------------------------------------ gating
    def _publish(self, pub, msg) -> None:
        # Every output goes through here (and is recorded here): nothing but /diagnostics while inactive.
        if self._active or pub is self.pub_diag:
            super()._publish(pub, msg)

    def _answer_tool_change_now(self, tool) -> None:
        if self._active:  # inactive: the tool waits in the inbox, answered on activation
            super()._answer_tool_change_now(tool)

    def diagnostic_status(self) -> list:
        statuses = super().diagnostic_status()
        statuses[0].values.append(KeyValue(key="lifecycle_state", value=self._lifecycle))
        return statuses

    # ------------------------------------------------------------------------------ teardown
    def destroy_node(self) -> None:
        # rclpy's destroy_node leaves the lifecycle services (owned by the state machine) on the graph
        # until the object is garbage-collected; a client could then match this dead node's services.
        self._state_machine.destroy_when_not_in_use()
        super().destroy_node()

    def _entities(self) -> tuple:
        return tuple(set(group) for group in (self.publishers, self.subscriptions, self.services, self.timers))

    def _since(self, before: tuple) -> tuple:
        return tuple(now - then for now, then in zip(self._entities(), before))

    def _teardown(self) -> None:
        """Undo configure: stop the worker and the recorder, destroy what configure created, drop the
        pipeline with its caches and the parameter callbacks (idempotent)."""
        self._active = False
        self.close()
        if self._created is not None:
            publishers, subscriptions, services, timers = self._created
            for t in timers:
                self.destroy_timer(t)
            for s in services:
                self.destroy_service(s)
            for s in subscriptions:
                self.destroy_subscription(s)
            for p in publishers:
                self.destroy_publisher(p)
            self._created = None
        for remove, callback in ((self.remove_pre_set_parameters_callback, self._pre_set_parameters),
                                 (self.remove_on_set_parameters_callback, self._on_set_parameters),
                                 (self.remove_post_set_parameters_callback, self._after_set_parameters)):
            try:
                remove(callback)
            except ValueError:  # configure failed before registering it
                pass
        self.worker = self.recording = None  # the pipeline with its caches, the configuration, the recorder
        self._lifecycle = "unconfigured"



def _refusing_invalid(change_state):
    """rclpy's ~/change_state raises RCLError for a transition id the current state does not have (a
    label gets success=False); the exception would end the executor's spin, i.e. the node. Answer
    success=False instead, as rclcpp does."""

    @functools.wraps(change_state)
    def callback(request, response):
        try:
            return change_state(request, response)
        except RCLError:
            response.success = False
            return response

    return callback
