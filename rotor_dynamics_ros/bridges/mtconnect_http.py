"""MTConnect over HTTP (ROS-free, standard library only): an agent client (/probe, /current, /sample
polled with from/count, /sample streamed with interval as multipart/x-mixed-replace) and the bridge
loop that follows the agent into a `BridgeCore` (common.py).

The loop: probe -> find the data items -> /current (the present values) -> stream /sample from
nextSequence, or poll it (the fallback when the agent answers `interval` with a plain document, or
mode "poll"). A new instanceId (agent restart) re-probes; a `from` older than firstSequence (a gap:
the agent's buffer wrapped past us; cppagent answers OUT_OF_RANGE naming `from`) re-reads /current;
`count` is sized to the agent's bufferSize (cppagent refuses a larger one); a connection failure is
reported and retried with exponential back-off, and so are repeated restarts and gaps.

Bounded whatever the agent does: every document or multipart part larger than max_document_bytes is
refused; every socket read has a timeout (timeout_s) and every document a deadline
(document_timeout_s, AGENT_DOCUMENT_MAX_S: connect, headers and body; a stream part after the
heartbeat), kept by a watchdog thread that shuts the socket down when it passes; stop() shuts the
socket down too, so it ends any read at once. The client keeps its own reference to the socket:
http.client drops `conn.sock` once a `Connection: close` answer's headers are read, so that reference
alone could not wake a read blocked in the body.
"""
from __future__ import annotations

import collections
import dataclasses
import errno
import http.client
import select
import socket
import ssl
import threading
import time
import urllib.parse

from ..numerics.limits import AGENT_DOCUMENT_MAX_S, AGENT_RESTARTS_PER_MINUTE, cap_text
from .common import Backoff, BridgeCore, RepeatLog
from .mtconnect import (DEFAULT_MAX_DOCUMENT_BYTES, MTConnectAgentError, MTConnectDocumentError, SpindleItems,
                        Streams, find_spindle_items, parse_devices, parse_streams)

_MAX_LINE = 64 * 1024  # a multipart boundary or header line
_CONNECT_POLL_S = 0.1  # a connect in progress checks for stop() this often
RESTART_WINDOW_S = 60.0  # AGENT_RESTARTS_PER_MINUTE counts restarts in this window


class AgentRestarted(Exception):
    """The agent's instanceId changed: its sequence numbers started again."""


class SequenceGap(Exception):
    """Observations were lost between two reads (from < firstSequence)."""


class CountRefused(Exception):
    """The agent refused `count` (larger than its buffer); the next request asks for fewer."""


class ClientStopped(Exception):
    """stop() ended the request."""


class DocumentDeadline(MTConnectDocumentError):
    """A document (or stream part) was not complete within document_timeout_s."""


class StreamingUnsupported(Exception):
    """The agent answered /sample?interval= with a plain document; `streams`: that document."""

    def __init__(self, streams: Streams):
        super().__init__("no multipart stream")
        self.streams = streams


@dataclasses.dataclass(frozen=True)
class AgentSettings:
    """agent_url: http://host:port[/prefix]; device: the device name or uuid ("" = found from /probe);
    mode: "auto" (stream, poll if the agent cannot), "stream" or "poll"; poll_interval_ms: the polling
    period and the streaming `interval` [ms]; heartbeat_ms: the streaming heartbeat [ms]; count: at
    most this many observations per document (and at most the agent's bufferSize); timeout_s: connect
    and per-read timeout [s]; document_timeout_s: deadline of one whole document, and of a stream part
    after the heartbeat [s]; reconnect_backoff_min_s/max_s [s]; max_document_bytes: larger
    documents/parts are refused."""

    agent_url: str = "http://localhost:5000"
    device: str = ""
    component: str = ""
    speed_data_item: str = ""
    tool_data_item: str = ""
    tool_asset_data_item: str = ""
    mode: str = "auto"
    poll_interval_ms: int = 100
    heartbeat_ms: int = 1000
    count: int = 1000
    timeout_s: float = 5.0
    document_timeout_s: float = AGENT_DOCUMENT_MAX_S
    reconnect_backoff_min_s: float = 0.5
    reconnect_backoff_max_s: float = 30.0
    max_document_bytes: int = DEFAULT_MAX_DOCUMENT_BYTES

    def __post_init__(self):
        url = urllib.parse.urlsplit(self.agent_url)
        if url.scheme not in ("http", "https") or not url.hostname:
            raise ValueError(f"agent_url: expected http://host:port[/path], got {self.agent_url!r}")
        if self.mode not in ("auto", "stream", "poll"):
            raise ValueError(f"mode: one of auto, stream, poll; got {self.mode!r}")
        for name in ("poll_interval_ms", "heartbeat_ms", "count", "max_document_bytes"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {getattr(self, name)!r}")
        for name in ("timeout_s", "document_timeout_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)!r}")
        Backoff(self.reconnect_backoff_min_s, self.reconnect_backoff_max_s, "reconnect_backoff_min_s/max_s")


def _shutdown(sock) -> None:
    """Wake any read blocked on `sock` in another thread (the reader then closes it)."""
    if sock is not None:
        try:
            sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass


class AgentClient:
    """Blocking requests to one agent over one kept-alive HTTP/1.1 connection (a new one after a
    stream or a failure). shutdown() from another thread ends a blocked connect or read within
    _CONNECT_POLL_S and refuses new ones; a watchdog thread ends a document past its deadline."""

    def __init__(self, settings: AgentSettings):
        self.s = settings
        url = urllib.parse.urlsplit(settings.agent_url)
        self._https = url.scheme == "https"
        self._host, self._port = url.hostname, url.port or (443 if self._https else 80)
        self._prefix = url.path.rstrip("/")
        self._conn = None
        self._sock = None       # the raw socket of _conn (ours: http.client may drop its own reference)
        self._reusable = False  # the connection is idle after a fully read plain answer
        self._shut = False
        self._deadline = None   # monotonic time by which the document being read must be complete
        self._expired = False   # the watchdog shut the socket down at the deadline
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._watchdog = threading.Thread(target=self._watch, name="mtconnect_deadline", daemon=True)
        self._watchdog.start()

    # ------------------------------------------------------------------ deadline and stop
    def _watch(self) -> None:
        with self._wake:
            while not self._shut:
                if self._deadline is None:
                    self._wake.wait()
                    continue
                left = self._deadline - time.monotonic()
                if left > 0:
                    self._wake.wait(left)
                    continue
                self._deadline, self._expired, self._reusable = None, True, False
                _shutdown(self._sock)

    def _arm(self, seconds: float) -> None:
        """From the reading thread: the document now being read must be complete within `seconds`."""
        with self._wake:
            self._deadline, self._expired = time.monotonic() + seconds, False
            self._wake.notify()

    def _disarm(self) -> None:
        with self._wake:
            self._deadline = None
            self._wake.notify()

    def _failure(self, exc: BaseException, what: str, seconds: float) -> BaseException:
        """What a failed read is: stopped, past its deadline, or `exc` itself."""
        if self._shut:
            return ClientStopped(f"{what}: stopped")
        if self._expired:
            return DocumentDeadline(f"{what}: no complete document within {seconds:g} s (document_timeout_s): "
                                    f"the agent sends too slowly or has stalled")
        return exc

    def shutdown(self) -> None:
        """From any thread: refuse new requests and wake a blocked connect or read (the socket is shut
        down; the reading thread closes the connection)."""
        with self._wake:
            self._shut = True
            self._wake.notify()
            sock = self._sock
        _shutdown(sock)

    def close(self) -> None:
        """From the reading thread: close the connection."""
        with self._lock:
            conn, sock, self._conn, self._sock, self._reusable = self._conn, self._sock, None, None, False
        _close(conn, sock)

    # ------------------------------------------------------------------ requests
    def _path(self, request: str, query: dict | None = None) -> str:
        dev = f"/{urllib.parse.quote(self.s.device)}" if self.s.device else ""
        q = f"?{urllib.parse.urlencode(query)}" if query else ""
        return f"{self._prefix}{dev}/{request}{q}"

    def _connect(self, timeout: float):
        """A connected socket (TLS for https), made with a non-blocking connect that checks for
        shutdown() and the deadline every _CONNECT_POLL_S (a blocking connect to an unreachable agent
        would hold stop() for timeout_s)."""
        end = time.monotonic() + timeout
        last = None
        for family, kind, proto, _, address in socket.getaddrinfo(self._host, self._port, type=socket.SOCK_STREAM):
            sock = socket.socket(family, kind, proto)
            with self._lock:
                if self._shut or self._expired:
                    sock.close()
                    raise ClientStopped("connect: stopped")
                self._sock = sock
            sock.setblocking(False)
            err = sock.connect_ex(address)
            while err in (errno.EINPROGRESS, errno.EALREADY, errno.EWOULDBLOCK):
                left = end - time.monotonic()
                if self._shut or self._expired or left <= 0:
                    sock.close()
                    if left <= 0 and not (self._shut or self._expired):
                        raise TimeoutError(f"connect to {self._host}:{self._port} timed out after {timeout:g} s")
                    raise ClientStopped("connect: stopped")
                _, ready, _ = select.select([], [sock], [], min(_CONNECT_POLL_S, left))
                if ready:
                    err = sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
            if err:
                sock.close()
                last = OSError(err, f"{errno.errorcode.get(err, err)} connecting to {self._host}:{self._port}")
                continue
            sock.setblocking(True)
            sock.settimeout(timeout)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if self._https:
                return ssl.create_default_context().wrap_socket(sock, server_hostname=self._host)
            return sock
        raise last or OSError(f"cannot resolve {self._host}")

    def _request(self, path: str, timeout: float, reuse: bool) -> http.client.HTTPResponse:
        with self._lock:
            if self._shut:
                raise ClientStopped("stopped")
            conn = self._conn if reuse and self._reusable else None
            self._reusable = False
            if conn is None:
                old, old_sock, self._conn, self._sock = self._conn, self._sock, None, None
        if conn is None:
            _close(old, old_sock)
            sock = self._connect(timeout)
            conn = http.client.HTTPConnection(self._host, self._port, timeout=timeout)
            conn.sock = sock
            with self._lock:
                self._conn = conn
        else:
            conn.sock.settimeout(timeout)
        conn.request("GET", path, headers={"Accept": "application/xml, text/xml, multipart/x-mixed-replace"})
        return conn.getresponse()

    def _read_body(self, resp, what: str) -> bytes:
        cap = self.s.max_document_bytes
        length = resp.getheader("Content-Length")
        if length is not None and length.isdigit() and int(length) > cap:
            raise MTConnectDocumentError(f"{what}: document of {length} bytes refused: larger than "
                                         f"max_document_bytes={cap}")
        # read() may return less than asked before the end (a slow agent): read on to the end, never
        # more than the cap (+1 to tell an oversize body)
        chunks, size = [], 0
        while size <= cap:
            chunk = resp.read(min(1 << 16, cap + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > cap:
            raise MTConnectDocumentError(f"{what}: document refused: larger than max_document_bytes={cap}")
        return b"".join(chunks)

    @staticmethod
    def _refuse_html(resp, what: str) -> None:
        # A web server's or a proxy's page, not an agent's document: refused before its body is read.
        ctype = resp.getheader("Content-Type", "")
        if ctype.lower().startswith("text/html"):
            raise MTConnectDocumentError(f"{what}: HTTP {resp.status} answered as {cap_text(ctype, 80)!r}, "
                                         f"not an MTConnect document (is agent_url an MTConnect agent?)")

    def _get(self, request: str, query: dict | None = None) -> bytes:
        what = f"/{request}"
        path = self._path(request, query)
        self._arm(self.s.document_timeout_s)
        try:
            try:
                resp = self._request(path, self.s.timeout_s, reuse=True)
            except (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError):
                if self._shut or self._expired:
                    raise
                resp = self._request(path, self.s.timeout_s, reuse=False)  # the agent closed an idle connection
            self._refuse_html(resp, what)
            body = self._read_body(resp, what)
            if self._shut or self._expired:  # a shut-down socket reads as the end of the body
                raise EOFError(f"{what}: the body ended early")
        except Exception as exc:
            failure = self._failure(exc, what, self.s.document_timeout_s)
            if failure is exc:
                raise
            raise failure from None
        finally:
            self._disarm()
        with self._lock:
            self._reusable = resp.isclosed() and not resp.will_close and not self._expired
        if resp.status != 200 and b"MTConnectError" not in body[:4096]:
            raise ConnectionError(f"{what}: HTTP {resp.status} {cap_text(resp.reason, 80)}")
        return body

    def probe(self):
        return parse_devices(self._get("probe"), self.s.max_document_bytes)

    def current(self) -> Streams:
        return parse_streams(self._get("current"), self.s.max_document_bytes, "/current")

    def sample(self, start: int, count: int) -> Streams:
        return parse_streams(self._get("sample", {"from": start, "count": count}), self.s.max_document_bytes)

    def stream(self, start: int, count: int):
        """Yield Streams parsed from each part of /sample?interval=&heartbeat=&from=&count=.
        StreamingUnsupported when the answer is a single document, EOFError when the agent closes,
        DocumentDeadline when a part is not complete within heartbeat + document_timeout_s."""
        s = self.s
        query = {"from": start, "count": count, "interval": s.poll_interval_ms, "heartbeat": s.heartbeat_ms}
        part_s = s.heartbeat_ms / 1000.0 + s.document_timeout_s
        self._arm(s.document_timeout_s)
        try:
            # A silent stream for longer than a heartbeat plus the timeout is a dead link.
            resp = self._request(self._path("sample", query), s.heartbeat_ms / 1000.0 + s.timeout_s, reuse=False)
            self._refuse_html(resp, "/sample")
            ctype = resp.getheader("Content-Type", "")
            if not ctype.lower().startswith("multipart/"):
                body = self._read_body(resp, "/sample")
                if self._shut or self._expired:
                    raise EOFError("/sample: the body ended early")
                raise StreamingUnsupported(parse_streams(body, s.max_document_bytes))
            boundary = resp.msg.get_param("boundary")
            if not boundary:
                raise MTConnectDocumentError(f"/sample: multipart answer without a boundary ({cap_text(ctype, 80)!r})")
            self._arm(part_s)
            for part in _parts(resp, boundary.encode("latin-1"), s.max_document_bytes):
                self._arm(part_s)  # the next part: within a heartbeat, and complete
                yield parse_streams(part, s.max_document_bytes)
            raise EOFError("/sample: the agent ended the stream")
        except (StreamingUnsupported, MTConnectAgentError):
            raise
        except Exception as exc:
            failure = self._failure(exc, "/sample", part_s)
            if failure is exc:
                raise
            raise failure from None
        finally:
            self._disarm()


def _close(conn, sock=None) -> None:
    _shutdown(sock)  # wakes a read blocked in another thread
    for c in (conn, sock):
        if c is not None:
            try:
                c.close()
            except OSError:
                pass


def _line(resp, what: str) -> bytes:
    line = resp.readline(_MAX_LINE)
    if not line:
        raise EOFError(f"{what}: the agent ended the stream")
    return line


def _parts(resp, boundary: bytes, cap: int):
    """The bodies of a multipart stream, each yielded as soon as it is complete: after its
    Content-length bytes when the part header gives one (cppagent does), else at the line that closes
    the document's root element, or at the next boundary line. A part past `cap` bytes is refused, so
    a runaway part cannot fill memory."""
    delim = b"--" + boundary
    ends = (b"</MTConnectStreams>", b"</MTConnectError>")
    line = _line(resp, "/sample")
    while True:
        while line.strip() not in (delim, delim + b"--"):  # the preamble, or what follows a body
            line = _line(resp, "/sample")
        if line.strip() == delim + b"--":
            return
        headers = {}
        while (line := _line(resp, "/sample").strip()):
            key, _, value = line.partition(b":")
            headers[key.strip().lower()] = value.strip()
        length = headers.get(b"content-length")
        if length is not None:
            n = int(length) if length.isdigit() else -1
            if not 0 <= n <= cap:
                raise MTConnectDocumentError(f"/sample: multipart part of {length.decode(errors='replace')} bytes "
                                             f"refused: larger than max_document_bytes={cap}")
            body = resp.read(n)
            if len(body) < n:
                raise EOFError("/sample: the agent ended the stream inside a part")
            yield body
            line = _line(resp, "/sample")
            continue
        chunks, size = [], 0
        while True:
            line = _line(resp, "/sample")
            if line.startswith(delim):
                break
            size += len(line)
            if size > cap:
                raise MTConnectDocumentError(f"/sample: multipart part refused: larger than max_document_bytes={cap}")
            chunks.append(line)
            if line.rstrip().endswith(ends):  # the document is complete: do not wait for the next part
                line = b""
                break
        yield b"".join(chunks)
        if not line:
            line = _line(resp, "/sample")



class MTConnectBridge:
    """Follows one agent into `core` on a thread of its own: start(), stop().

    Diagnostics-facing state: `items` (SpindleItems once probed), `instance_id`, `mode_in_use`
    ("stream"/"poll"), `count` (observations asked per /sample: the `count` setting, at most the
    agent's bufferSize), counters `probes`, `currents`, `gaps`, `restarts`, `documents`, and
    `restarts_last_minute()`.
    """

    def __init__(self, settings: AgentSettings, core: BridgeCore, log=None, clock=time.monotonic):
        self.s, self.core = settings, core
        self.client = AgentClient(settings)
        self._log = log or (lambda level, text: None)
        self._clock = clock
        self._repeat = RepeatLog(self._log, clock)  # gaps, restarts, a refused count: once per interval
        self._stop = threading.Event()
        self._thread = None
        self._backoff = Backoff(settings.reconnect_backoff_min_s, settings.reconnect_backoff_max_s)
        self.items: SpindleItems | None = None
        self.instance_id = None
        self.next_sequence = None
        self.count = settings.count
        self._tool = (None, None)  # the last tool number and tool asset id read (None: UNAVAILABLE)
        self.mode_in_use = "poll" if settings.mode == "poll" else "stream"
        self.probes = self.currents = self.gaps = self.restarts = self.documents = 0
        self._restart_times = collections.deque()  # clock times of the restarts in the last RESTART_WINDOW_S
        self._restarts_in_row = 0  # restarts since the last usable /sample
        self._resyncs_in_row = 0   # gaps and refused counts since the last usable /sample
        self._warnings: dict = {}  # key -> text: this client's WARNs on /diagnostics

    def start(self) -> None:
        self._thread = threading.Thread(target=self.run, name="mtconnect_bridge", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """End the loop: any connect or read in progress is ended at once (the socket is shut down),
        so the thread ends within a few ms whatever the agent does; waits at most `timeout` s."""
        self._stop.set()
        self.client.shutdown()
        if self._thread is not None:
            self._thread.join(timeout)

    def restarts_last_minute(self) -> int:
        now = self._clock()
        while self._restart_times and now - self._restart_times[0] > RESTART_WINDOW_S:
            self._restart_times.popleft()
        return len(self._restart_times)

    def _warn(self, key: str, text: str) -> None:
        """Set ("" clears) one of this client's WARNs on /diagnostics."""
        if text:
            self._warnings[key] = text
        else:
            self._warnings.pop(key, None)
        self.core.on_client_warning("; ".join(self._warnings.values()))

    def run(self) -> None:
        backoff = self._backoff
        while not self._stop.is_set():
            try:
                self._session()
            except AgentRestarted as exc:
                self._restarted(str(exc))
                self._stop.wait(backoff.next())  # a flapping instanceId must not make a tight loop
            except (SequenceGap, CountRefused) as exc:
                self._resyncs_in_row += 1
                if isinstance(exc, SequenceGap):
                    self.gaps += 1
                    self._repeat("gap", "warn", f"MTConnect sequence gap ({exc}): reading /current again")
                else:
                    self._repeat("count", "warn", f"MTConnect agent refused count ({exc}): asking for "
                                                  f"{self.count} observations per /sample")
                if self._resyncs_in_row > 1:  # a gap loop: back off, and say so
                    self._warn("resync", f"MTConnect: {self._resyncs_in_row} gaps or refused counts in a row "
                                         f"without a usable /sample (last: {exc})")
                    self._stop.wait(backoff.next())
            except Exception as exc:  # noqa: BLE001 - the loop reports every failure and retries
                if self._stop.is_set():
                    break
                reason = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
                self.core.on_connection_error(f"{self.s.agent_url}: {reason}")
                self._log("error", cap_text(f"MTConnect: {reason}"))
                if isinstance(exc, ValueError) and not isinstance(exc, MTConnectDocumentError):
                    self.items = None  # a configuration problem found in /probe: probe again next time
                if isinstance(exc, MTConnectAgentError) and "NO_DEVICE" in exc.codes:
                    self.items = None  # the agent's devices changed: probe again
                self._stop.wait(backoff.next())
        self.client.close()

    def _restarted(self, reason: str) -> None:
        self.restarts += 1
        self._restarts_in_row += 1
        self._tool = (None, None)
        self.items = None
        self._restart_times.append(self._clock())
        recent = self.restarts_last_minute()
        if recent > AGENT_RESTARTS_PER_MINUTE or self._restarts_in_row > AGENT_RESTARTS_PER_MINUTE:
            text = (f"MTConnect agent restarted {recent} times in the last {RESTART_WINDOW_S:.0f} s, "
                    f"{self._restarts_in_row} in a row without a usable /sample (last: {reason}); "
                    f"probing again with back-off")
            self._warn("restarts", text)
            self._repeat("restart", "warn", text)
        else:
            self._log("info", cap_text(f"MTConnect agent restarted ({reason}): probing again"))

    def _session(self) -> None:
        if self.items is None:
            devices = self.client.probe()
            self.probes += 1
            self.items = find_spindle_items(devices, self.s.device, self.s.component, self.s.speed_data_item,
                                            self.s.tool_data_item, self.s.tool_asset_data_item)
            self.instance_id = devices.header.instance_id
            self._size_count(devices.header.buffer_size, probed=True)
        cur = self.client.current()
        self.currents += 1
        if cur.header.instance_id != self.instance_id:
            raise AgentRestarted(f"instanceId {self.instance_id} -> {cur.header.instance_id}")
        self._size_count(cur.header.buffer_size)
        self.core.on_connected(f"{self.s.agent_url} device {self.items.device}")
        self._apply(cur, -1)
        self.next_sequence = cur.header.next_sequence
        try:
            self._follow()
        except MTConnectAgentError as exc:
            h = exc.header
            if h is not None and h.instance_id != self.instance_id:
                raise AgentRestarted(f"instanceId {self.instance_id} -> {h.instance_id}") from None
            if exc.names("OUT_OF_RANGE", "count"):  # a buffer smaller than count (cppagent: count <= bufferSize)
                self._shrink_count(exc)
                raise CountRefused(str(exc)) from None
            if "OUT_OF_RANGE" in exc.codes:  # cppagent's answer to a `from` that left its buffer
                raise SequenceGap(str(exc)) from None
            raise

    def _size_count(self, buffer_size, probed: bool = False) -> None:
        """count: the setting, at most the agent's bufferSize (cppagent refuses a larger count); set
        anew from /probe, only lowered by a later header or a refusal."""
        if probed:
            self.count = self.s.count
        if buffer_size is not None and buffer_size >= 1:
            self.count = min(self.count, buffer_size)

    def _shrink_count(self, exc: MTConnectAgentError) -> None:
        maximum = next((e.maximum for e in exc.errors if e.parameter == "count" and e.maximum is not None), None)
        self.count = max(1, min(self.count - 1, maximum) if maximum is not None else self.count // 2)

    def _follow(self) -> None:
        if self.mode_in_use == "stream":
            try:
                for doc in self.client.stream(self.next_sequence, self.count):
                    self._handle(doc)
                    if self._stop.is_set():
                        return
            except StreamingUnsupported as exc:
                if self.s.mode == "stream":
                    raise MTConnectDocumentError("/sample: the agent does not stream (mode stream)") from None
                self._log("warn", "MTConnect agent answered interval= with a plain document: polling")
                self.mode_in_use = "poll"
                self._handle(exc.streams)
        while not self._stop.is_set():
            doc = self.client.sample(self.next_sequence, self.count)
            more = self._handle(doc)
            if not more:
                self._stop.wait(self.s.poll_interval_ms / 1000.0)

    def _check(self, header, start: int) -> None:
        if header is not None and header.instance_id != self.instance_id:
            raise AgentRestarted(f"instanceId {self.instance_id} -> {header.instance_id}")
        if header is not None and header.first_sequence is not None and start < header.first_sequence:
            raise SequenceGap(f"from={start} < firstSequence={header.first_sequence}")

    def _handle(self, doc: Streams) -> bool:
        """Apply one /sample document read from next_sequence; True when the agent holds more."""
        start = self.next_sequence
        self._check(doc.header, start)
        self.documents += 1
        # Only a usable /sample proves the agent works (not /current alone): the back-off, the gap
        # and restart runs start again, and their WARNs clear (a restart WARN once the rate is low).
        self._backoff.reset()
        self._restarts_in_row = self._resyncs_in_row = 0
        if self._warnings:
            self._warn("resync", "")
            self._repeat.clear("gap")
            if self.restarts_last_minute() <= AGENT_RESTARTS_PER_MINUTE:
                self._warn("restarts", "")
                self._repeat.clear("restart")
        self._apply(doc, start - 1)
        self.next_sequence = max(start, doc.header.next_sequence)
        return doc.header.next_sequence <= doc.header.last_sequence and doc.header.next_sequence > start

    def _apply(self, doc: Streams, after: int) -> None:
        """The latest observation of each followed data item (the node wants the present state; older
        values in the same document are superseded)."""
        items = self.items
        got = False
        if items.speed is not None and (o := doc.latest(items.speed.id, after)) is not None:
            self.core.on_speed(o.value, unavailable=o.value is None, where=f"speed_data_item {items.speed.id}")
            got = True
        num = doc.latest(items.tool_number.id, after) if items.tool_number is not None else None
        asset = doc.latest(items.tool_asset.id, after) if items.tool_asset is not None else None
        if num is not None or asset is not None:
            # Both kept: an asset id names the tool when it is a library id, else the number does.
            self._tool = (num.value if num is not None else self._tool[0],
                          asset.value if asset is not None else self._tool[1])
            self.core.on_tool(*self._tool, unavailable=self._tool == (None, None))
            got = True
        if not got:
            self.core.on_alive()  # a heartbeat or other items: the agent is live, our values hold
