"""A small real MTConnect agent for the tests and the benchmark (not a test module): http.server on
127.0.0.1 (threaded, HTTP/1.1) serving /probe (MTConnectDevices), /current and /sample (MTConnectStreams)
in the standard's XML, /sample?interval= as a chunked multipart/x-mixed-replace stream, with a ring
buffer of observations (firstSequence moves on when it wraps) and an instanceId that restart() changes.

Device "VMC": a rotary table C (ROTARY_VELOCITY ACTUAL, not the spindle), the spindle S (a Rotary whose
ROTARY_MODE is SPINDLE: ROTARY_VELOCITY ACTUAL `s_speed` and COMMANDED `s_cmd`), X POSITION, and a
Path with TOOL_NUMBER `tool_num` and TOOL_ASSET_ID `tool_asset`. A second layout ("legacy") serves
the deprecated SPINDLE_SPEED on a Spindle component, in the 1.1 namespace.
"""
from __future__ import annotations

import http.server
import re
import socket
import threading
import time
import urllib.parse
from datetime import datetime, timezone
from xml.etree import ElementTree
from xml.sax.saxutils import escape

ITEMS_2X = [  # (id, type, subType, category, component tag, component id, component name)
    ("avail", "AVAILABILITY", "", "EVENT", "Device", "vmc", "VMC"),
    ("c_speed", "ROTARY_VELOCITY", "ACTUAL", "SAMPLE", "Rotary", "c", "C"),
    ("s_mode", "ROTARY_MODE", "", "EVENT", "Rotary", "s", "S"),
    ("s_speed", "ROTARY_VELOCITY", "ACTUAL", "SAMPLE", "Rotary", "s", "S"),
    ("s_cmd", "ROTARY_VELOCITY", "COMMANDED", "SAMPLE", "Rotary", "s", "S"),
    ("x_pos", "POSITION", "ACTUAL", "SAMPLE", "Linear", "x", "X"),
    ("tool_num", "TOOL_NUMBER", "", "EVENT", "Path", "p1", "path"),
    ("tool_asset", "TOOL_ASSET_ID", "", "EVENT", "Path", "p1", "path"),
]
ITEMS_LEGACY = [
    ("avail", "AVAILABILITY", "", "EVENT", "Device", "vmc", "VMC"),
    ("sspeed", "SPINDLE_SPEED", "ACTUAL", "SAMPLE", "Spindle", "spindle", "S"),
    ("sovr", "SPINDLE_SPEED", "OVERRIDE", "SAMPLE", "Spindle", "spindle", "S"),
    ("tool_num", "TOOL_NUMBER", "", "EVENT", "Path", "p1", "path"),
]
_ELEMENT = {"ROTARY_VELOCITY": "RotaryVelocity", "SPINDLE_SPEED": "SpindleSpeed", "POSITION": "Position",
            "TOOL_NUMBER": "ToolNumber", "TOOL_ASSET_ID": "ToolAssetId", "AVAILABILITY": "Availability",
            "ROTARY_MODE": "RotaryMode"}

# cppagent's Error::nameForCode (src/mtconnect/sink/rest_sink/error.cpp): the 2.6+ element per errorCode
ERROR_NAMES = {"ASSET_NOT_FOUND": "AssetNotFound", "INTERNAL_ERROR": "InternalError",
               "INVALID_REQUEST": "InvalidRequest", "INVALID_URI": "InvalidURI", "INVALID_XPATH": "InvalidXPath",
               "NO_DEVICE": "NoDevice", "OUT_OF_RANGE": "OutOfRange", "QUERY_ERROR": "QueryError",
               "TOO_MANY": "TooMany", "UNAUTHORIZED": "Unauthorized", "UNSUPPORTED": "Unsupported",
               "INVALID_PARAMETER_VALUE": "InvalidParameterValue", "INVALID_QUERY_PARAMETER": "InvalidQueryParameter"}

ENTITY_BOMB = (b'<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
               + b"".join(b' <!ENTITY lol%d "%s">\n' % (i, b"".join(b"&lol%s;" % (b"" if i == 1 else b"%d" % (i - 1))
                                                                   for _ in range(10))) for i in range(1, 10))
               + b']>\n<MTConnectDevices xmlns="urn:mtconnect.org:MTConnectDevices:1.3">&lol9;</MTConnectDevices>\n')
EXTERNAL_ENTITY = (b'<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n'
                   b'<MTConnectStreams xmlns="urn:mtconnect.org:MTConnectStreams:1.3">&xxe;</MTConnectStreams>\n')


def items_from_probe(probe: bytes) -> list:
    """The data items of a real MTConnectDevices document as ITEMS_2X rows (id, type, subType,
    category, component tag, component id, component name), each with the component whose DataItems
    holds it (read with the standard library: a fixture of the tests, not the bridge's parser)."""
    root = ElementTree.fromstring(probe)
    local = lambda tag: tag.rpartition("}")[2]  # noqa: E731
    rows, stack = [], [(root, root)]
    while stack:
        elem, comp = stack.pop()
        for child in elem:
            name = local(child.tag)
            if name == "DataItem" and local(elem.tag) == "DataItems" and child.get("id"):
                rows.append((child.get("id"), child.get("type", ""), child.get("subType", ""),
                             child.get("category", ""), local(comp.tag), comp.get("id", ""), comp.get("name", "")))
            elif name in ("DataItems", "Components", "Devices") or name[0].isupper():
                stack.append((child, comp if name in ("DataItems", "Components", "Devices") else child))
    return rows


def _now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


class TestAgent:
    """start() / stop(); url; set(item_id, value) appends an observation; restart() = a new
    instanceId and sequences from 1; `one_shot[path] = bytes` (or (status, bytes)) serves that body
    once for a request path (/probe, /current, /sample), `always[path]` every time;
    `streaming=False` answers interval= with a plain document; `part_length=False` frames stream parts
    by boundary only; `gap_style`: "error" (cppagent's OUT_OF_RANGE) or "document" (a document whose
    firstSequence is past `from`); `before_sample`: a callable run before each /sample answer;
    `requests`: counts per request path.

    As cppagent 2.x does: errors in the schema of `version` (before 2.6 `<Error errorCode=...>text`,
    from 2.6 one element per error, `<OutOfRange errorCode=...><ErrorMessage>` with its
    QueryParameter), cppagent's texts ("'from' must be greater than 16"), a `count` above bufferSize
    refused (`check_count`), an unknown device answered NO_DEVICE.

    Hostile behaviour, for the bridge's bounds: `drip[path] = s` sends that document one byte every s
    seconds after its headers (`Connection: close`, a Content-Length only if `drip_length`);
    `html_stream` answers interval= with an endless text/html body dripped the same way; `hang[path]`
    accepts and never answers; `flap` gives every document a new instanceId."""

    __test__ = False  # not a pytest class

    def __init__(self, layout: str = "2x", version: str = "2.0", buffer_size: int = 1024, device: str = "VMC",
                 probe: bytes | None = None):
        self.items = ITEMS_LEGACY if layout == "legacy" else ITEMS_2X
        self._probe = probe  # a real agent's MTConnectDevices document, served with this agent's Header
        if probe is not None:
            self.items = items_from_probe(probe)
        self.version, self.buffer_size, self.device = version, buffer_size, device
        self.header_buffer_size = True  # False: Headers without bufferSize (as some agents write them)
        self.streaming, self.part_length, self.gap_style = True, True, "error"
        self.check_count = True
        self.before_sample = None
        self.one_shot: dict = {}
        self.always: dict = {}
        self.drip: dict = {}
        self.hang: set = set()
        self.drip_length = False  # True: a dripped document says its Content-Length (else Connection: close ends it)
        self.html_stream = False
        self.flap = False
        self._stopped = threading.Event()
        self.requests: dict = {}
        self._cond = threading.Condition()
        self.instance_id = 1000
        self._reset()
        agent = self

        class Handler(http.server.BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args):
                pass

            def setup(self):
                super().setup()
                # Headers and body go out in separate writes; with Nagle's algorithm the body would
                # wait for the client's delayed ACK (~40 ms), an artefact no real agent shows.
                self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

            def do_GET(self):
                agent._serve(self)

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self._thread = None

    # ------------------------------------------------------------------ state
    def _reset(self) -> None:
        self.buffer = []  # (sequence, item id, value, timestamp)
        self.next_sequence = 1
        for item in self.items:
            self._append(item[0], "AVAILABLE" if item[1] == "AVAILABILITY" else
                         "SPINDLE" if item[1] == "ROTARY_MODE" else "UNAVAILABLE")

    def _append(self, item_id: str, value) -> None:
        self.buffer.append((self.next_sequence, item_id, str(value), _now()))
        self.next_sequence += 1
        del self.buffer[:-self.buffer_size]

    def set(self, item_id: str, value) -> int:
        """Append an observation; its sequence number."""
        with self._cond:
            self._append(item_id, value)
            self._cond.notify_all()
            return self.next_sequence - 1

    def restart(self) -> None:
        with self._cond:
            self.instance_id += 1
            self._reset()
            self._cond.notify_all()

    def start(self) -> "TestAgent":
        self._thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stopped.set()  # ends the drips and hangs
        with self._cond:
            self.instance_id = -1  # ends the streams
            self._cond.notify_all()
        self.httpd.shutdown()
        self.httpd.server_close()

    # ------------------------------------------------------------------ documents
    def _buffer_attr(self) -> str:
        return f'bufferSize="{self.buffer_size}" ' if self.header_buffer_size else ""

    def probe_xml(self) -> bytes:
        if self._probe is not None:  # the real document, with this agent's instanceId and bufferSize
            header = f'<Header creationTime="{_now()}" sender="test" instanceId="{self.instance_id}" ' \
                     f'version="{self.version}" {self._buffer_attr()}assetBufferSize="8" assetCount="0"/>'
            return re.sub(rb"<Header\b[^>]*/>", header.encode(), self._probe, count=1)
        ns = f"urn:mtconnect.org:MTConnectDevices:{self.version}"
        comps: dict = {}
        for item in self.items:
            comps.setdefault((item[4], item[5], item[6]), []).append(item)

        def data_items(items):
            out = []
            for i, t, st, cat, *_ in items:
                sub = f' subType="{st}"' if st else ""
                units = ' units="REVOLUTION/MINUTE"' if t in ("ROTARY_VELOCITY", "SPINDLE_SPEED") and st != "OVERRIDE" else ""
                body = "<Constraints><Value>SPINDLE</Value></Constraints>" if t == "ROTARY_MODE" else ""
                out.append(f'<DataItem id="{i}" type="{t}"{sub} category="{cat}"{units}>{body}</DataItem>')
            return "<DataItems>" + "".join(out) + "</DataItems>"

        dev_items = data_items(comps.pop(("Device", "vmc", "VMC"), []))
        axes = "".join(f'<{tag} id="{cid}" name="{name}">{data_items(items)}</{tag}>'
                       for (tag, cid, name), items in comps.items() if tag in ("Rotary", "Linear", "Spindle"))
        paths = "".join(f'<{tag} id="{cid}" name="{name}">{data_items(items)}</{tag}>'
                        for (tag, cid, name), items in comps.items() if tag == "Path")
        return (f'<?xml version="1.0" encoding="UTF-8"?>\n<MTConnectDevices xmlns:m="{ns}" xmlns="{ns}">'
                f'<Header creationTime="{_now()}" sender="test" instanceId="{self.instance_id}" version="{self.version}" '
                f'{self._buffer_attr()}assetBufferSize="8" assetCount="0"/>'
                f'<Devices><Device id="vmc" name="{self.device}" uuid="vmc-001">{dev_items}'
                f'<Components><Axes id="a" name="base"><Components>{axes}</Components></Axes>'
                f'<Controller id="cont" name="controller"><Components>{paths}</Components></Controller>'
                f'</Components></Device></Devices></MTConnectDevices>\n').encode()

    def streams_xml(self, observations, first: int | None = None) -> bytes:
        ns = f"urn:mtconnect.org:MTConnectStreams:{self.version}"
        meta = {i[0]: i for i in self.items}
        comps: dict = {}
        for seq, item_id, value, ts in observations:
            i = meta[item_id]
            comps.setdefault((i[4], i[5], i[6]), []).append((seq, i, value, ts))
        body = []
        for (tag, cid, name), obs in comps.items():
            groups = {"Samples": [], "Events": []}
            for seq, i, value, ts in obs:
                sub = f' subType="{i[2]}"' if i[2] else ""
                el = _ELEMENT.get(i[1]) or "".join(w.capitalize() for w in i[1].split("_"))
                groups["Samples" if i[3] == "SAMPLE" else "Events"].append(
                    f'<{el} dataItemId="{i[0]}" timestamp="{ts}" sequence="{seq}"{sub}>{escape(value)}</{el}>')
            inner = "".join(f"<{g}>{''.join(v)}</{g}>" for g, v in groups.items() if v)
            body.append(f'<ComponentStream component="{tag}" name="{name}" componentId="{cid}">{inner}</ComponentStream>')
        firsts = self.buffer[0][0] if first is None else first
        return (f'<?xml version="1.0" encoding="UTF-8"?>\n<MTConnectStreams xmlns:m="{ns}" xmlns="{ns}">'
                f'<Header creationTime="{_now()}" sender="test" instanceId="{self.instance_id}" version="{self.version}" '
                f'{self._buffer_attr()}nextSequence="{{next}}" firstSequence="{firsts}" '
                f'lastSequence="{self.next_sequence - 1}"/>'
                f'<Streams><DeviceStream name="{self.device}" uuid="vmc-001">{"".join(body)}</DeviceStream>'
                f'</Streams></MTConnectStreams>\n').encode()

    def error_xml(self, code: str, text: str, parameter: str = "", value="", minimum=None, maximum=None,
                  uri: str = "/", request: str = "MTConnectStreams") -> bytes:
        """An MTConnectError document in the schema of `version`: before 2.6 the <Error> list, from 2.6
        one element per error (cppagent's XmlPrinter::printError), its QueryParameter when given."""
        ns = f"urn:mtconnect.org:MTConnectError:{self.version}"
        if tuple(int(x) for x in self.version.split(".")[:2]) >= (2, 6):
            name = ERROR_NAMES.get(code, "InternalError")
            query = ""
            if parameter:
                bounds = "".join(f"<{k}>{v}</{k}>" for k, v in (("Value", value), ("Minimum", minimum),
                                                               ("Maximum", maximum)) if v is not None)
                query = f'<QueryParameter name="{parameter}">{bounds}</QueryParameter>'
            error = (f'<{name} errorCode="{code}"><ErrorMessage>{escape(text)}</ErrorMessage>'
                     f'<Request>{request}</Request><URI>{escape(uri)}</URI>{query}</{name}>')
        else:
            error = f'<Error errorCode="{code}">{escape(text)}</Error>'
        return (f'<?xml version="1.0" encoding="UTF-8"?>\n<MTConnectError xmlns="{ns}">'
                f'<Header creationTime="{_now()}" sender="test" instanceId="{self.instance_id}" version="{self.version}" '
                f'{self._buffer_attr()}/><Errors>{error}</Errors></MTConnectError>\n').encode()

    def _current(self) -> bytes:
        latest = {}
        for obs in self.buffer:
            latest[obs[1]] = obs
        return self.streams_xml(sorted(latest.values())).replace(b"{next}", str(self.next_sequence).encode())

    def _sample(self, start: int | None, count: int, uri: str = "/sample"):
        """(status, body) for /sample from `start`, checked as cppagent's RestService::fetchSampleData
        checks `from` and `count` (checkRange: from in (first - 1, next + 1), count in (0, bufferSize + 1))."""
        first = self.buffer[0][0]
        start = first if start is None else start
        if start < first or start > self.next_sequence:
            if self.gap_style == "error" or start > self.next_sequence:
                text = (f"'from' must be greater than {first - 1}" if start < first
                        else f"'from' must be less than {self.next_sequence + 1}")
                return 400, self.error_xml("OUT_OF_RANGE", text, "from", start, first, self.next_sequence, uri)
            start = first
        if self.check_count and not 0 < count <= self.buffer_size:
            text = (f"'count' must be less than {self.buffer_size + 1}" if count > 0
                    else "'count' must not be zero(0)")
            return 400, self.error_xml("OUT_OF_RANGE", text, "count", count, 1, self.buffer_size, uri)
        obs = [o for o in self.buffer if o[0] >= start][:count]
        nxt = obs[-1][0] + 1 if obs else max(start, self.next_sequence)
        return 200, self.streams_xml(obs).replace(b"{next}", str(nxt).encode())

    # ------------------------------------------------------------------ HTTP
    def _serve(self, h) -> None:
        url = urllib.parse.urlsplit(h.path)
        parts = [p for p in url.path.split("/") if p]
        unknown = None
        if len(parts) == 2:
            if parts[0] not in (self.device, "vmc-001"):
                unknown = parts[0]
            parts = parts[1:]
        request = "/" + (parts[0] if parts else "")
        self.requests[request] = self.requests.get(request, 0) + 1
        q = {k: v[-1] for k, v in urllib.parse.parse_qs(url.query).items()}
        if self.flap:
            with self._cond:
                self.instance_id += 1
        if request in self.hang:
            self._stopped.wait()
            return
        if request in self.one_shot or request in self.always:
            answer = self.one_shot.pop(request) if request in self.one_shot else self.always[request]
            status, body = answer if isinstance(answer, tuple) else (200, answer)
            return self._send(h, status, body)
        if unknown is not None:  # cppagent's RestService::checkDevice
            return self._send(h, 404, self.error_xml("NO_DEVICE", f"Could not find the device '{unknown}'",
                                                     uri=h.path, request="MTConnectDevices"))
        if request in self.drip:
            with self._cond:
                body = self.probe_xml() if request == "/probe" else self._current()
            return self._drip(h, body, self.drip[request], "text/xml", len(body) if self.drip_length else None)
        if request == "/probe":
            return self._send(h, 200, self.probe_xml())
        if request == "/current":
            with self._cond:
                return self._send(h, 200, self._current())
        if request != "/sample":
            return self._send(h, 404, self.error_xml("UNSUPPORTED", f"no {request}"))
        if self.before_sample is not None:
            self.before_sample()
        start = int(q["from"]) if "from" in q else None
        count = int(q.get("count", 100))
        if "interval" in q and self.html_stream:  # a proxy's or web server's endless page
            return self._drip(h, b"<html><body>" + b"please wait " * 100_000, 0.5, "text/html", None)
        if "interval" in q and self.streaming:
            return self._stream(h, start, count, int(q["interval"]), int(q.get("heartbeat", 10000)), h.path)
        with self._cond:
            status, body = self._sample(start, count, h.path)
        self._send(h, status, body)

    def _drip(self, h, body: bytes, every_s: float, ctype: str, length) -> None:
        """Headers at once (Connection: close), then `body` one byte every `every_s` s."""
        h.send_response(200)
        h.send_header("Content-Type", ctype)
        if length is not None:
            h.send_header("Content-Length", str(length))
        h.send_header("Connection", "close")
        h.end_headers()
        h.wfile.flush()
        try:
            for k in range(len(body)):
                if self._stopped.wait(every_s):
                    break
                h.wfile.write(body[k:k + 1])
                h.wfile.flush()
        except OSError:  # the bridge went away
            pass
        h.close_connection = True

    def _send(self, h, status: int, body: bytes) -> None:
        h.send_response(status)
        h.send_header("Content-Type", "text/xml")
        h.send_header("Content-Length", str(len(body)))
        h.end_headers()
        h.wfile.write(body)

    def _stream(self, h, start, count: int, interval_ms: int, heartbeat_ms: int, uri: str = "/sample") -> None:
        boundary = "a8e12eced4fb871ac096a99bf9728425"
        with self._cond:
            instance = self.instance_id
            status, body = self._sample(start, count, uri)
        if status != 200:
            return self._send(h, status, body)
        h.send_response(200)
        h.send_header("Content-Type", f"multipart/x-mixed-replace;boundary={boundary}")
        h.send_header("Transfer-Encoding", "chunked")
        h.end_headers()
        nxt = start if start is not None else self.buffer[0][0]
        try:
            while True:
                with self._cond:
                    if self.instance_id != instance:
                        break
                    status, body = self._sample(nxt, count)
                    if status != 200:
                        break
                    nxt = int(body.split(b'nextSequence="')[1].split(b'"')[0])
                length = f"Content-length: {len(body)}\r\n" if self.part_length else ""
                part = f"--{boundary}\r\nContent-type: text/xml\r\n{length}\r\n".encode() + body + b"\r\n"
                h.wfile.write(b"%x\r\n%s\r\n" % (len(part), part))
                h.wfile.flush()
                sent = time.monotonic()
                with self._cond:  # wait for news or the heartbeat; parts at most once per interval
                    if self.instance_id == instance and self.next_sequence <= nxt:
                        self._cond.wait(heartbeat_ms / 1000.0)
                time.sleep(max(0.0, interval_ms / 1000.0 - (time.monotonic() - sent)))
            h.wfile.write(b"0\r\n\r\n")
        except (BrokenPipeError, ConnectionResetError, OSError):
            pass
        h.close_connection = True
