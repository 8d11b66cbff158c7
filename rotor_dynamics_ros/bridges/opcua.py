"""OPC UA client of the `opcua_bridge` (ROS-free; asyncua): monitored items (a subscription, not
polling) on the actual spindle speed and the active tool number, fed into a `BridgeCore`.

Default node ids (empty parameters), after OPC 40502 (CNC Systems): an OPC UA server exposes the CNC
as the object `CncInterface` (CncInterfaceType) in the Objects folder, in the namespace
http://opcfoundation.org/UA/CNC; `CncSpindleList` holds the spindles (CncSpindleType) whose `ActSpeed`
(Double, AnalogUnitRangeType) is the actual speed, and `CncChannelList` the channels (CncChannelType)
whose `ToolId` (UInt32, "ID of active tool; returns zero if no tool is present") is the active tool.
Instance node ids are the server's choice, so the defaults are browse paths, resolved at every
connection (the namespace index may change when the server restarts):
  speed: Objects/CncInterface/CncSpindleList/<first spindle>/ActSpeed
  tool:  Objects/CncInterface/CncChannelList/<first channel>/ToolId   (optional: skipped if absent)
Vendor servers (e.g. Sinumerik's /Channel/Spindle/actSpeed) are reached through speed_node_id and
tool_node_id in the standard string form: ns=<index>;i=<uint>|s=<string>|g=<guid>|b=<base64>, or
nsu=<namespace uri>;... (robust against index changes).

Monitored items use the DataChangeTrigger StatusValueTimestamp, so a controller that refreshes the
speed's source timestamp every cycle also proves it is current (the stale check counts updates);
the dead band is applied by the bridge (common.py), not by the server.
"""
from __future__ import annotations

import asyncio
import base64
import dataclasses
import re
import threading
import urllib.parse
import uuid

from ..numerics.files import InputFileError, check_regular_file, read_regular_file
from ..numerics.limits import CERTIFICATE_FILE_MAX_BYTES, cap_text
from .common import Backoff, BridgeCore

CNC_NAMESPACE_URI = "http://opcfoundation.org/UA/CNC"
DEFAULT_APPLICATION_URI = "urn:rotor_dynamics_ros:opcua_bridge"
SECURITY = ("None", "Basic256Sha256")
_NODE_ID = re.compile(r"^(?:(?:ns=(?P<ns>\d+)|nsu=(?P<nsu>[^;]+));)?(?P<kind>[isgb])=(?P<id>.+)$", re.S)


@dataclasses.dataclass(frozen=True)
class NodeIdSpec:
    """A parsed node id: kind i (numeric), s (string), g (GUID), b (opaque, base64); the namespace
    by index, or by URI (namespace_uri set, namespace_index None)."""

    text: str
    kind: str
    identifier: object
    namespace_index: int | None = 0
    namespace_uri: str | None = None


def parse_node_id(text: str, field: str = "node_id") -> NodeIdSpec:
    """NodeIdSpec of `text` in the OPC UA string form (Part 6, 5.3.1.10); ValueError naming `field`."""
    m = _NODE_ID.match(str(text).strip())
    hint = ("expected ns=<index>;i=<integer>, ns=<index>;s=<string>, ns=<index>;g=<guid>, ns=<index>;b=<base64> "
            "or nsu=<uri>;... in place of ns=")
    if not m:
        raise ValueError(f"{field}: {text!r} is not an OPC UA node id ({hint})")
    kind, ident = m["kind"], m["id"]
    try:
        if kind == "i":
            value = int(ident)
            if not 0 <= value <= 0xFFFFFFFF:
                raise ValueError
            ident = value
        elif kind == "g":
            ident = uuid.UUID(ident)
        elif kind == "b":
            ident = base64.b64decode(ident, validate=True)
    except ValueError:
        raise ValueError(f"{field}: {text!r}: the {kind}= identifier {m['id']!r} is not valid ({hint})") from None
    ns = m["ns"]
    if ns is not None and int(ns) > 0xFFFF:
        raise ValueError(f"{field}: {text!r}: namespace index {ns} is above 65535")
    return NodeIdSpec(text=str(text).strip(), kind=kind, identifier=ident,
                      namespace_index=None if m["nsu"] else int(ns or 0), namespace_uri=m["nsu"])


@dataclasses.dataclass(frozen=True)
class OpcUaSettings:
    """endpoint: opc.tcp://host:port[/path]; speed_node_id / tool_node_id: node ids ("" = the OPC
    40502 defaults above; tool_node_id "none" = no tool); security: None or Basic256Sha256 (mode
    SignAndEncrypt, with certificate and private_key files, PEM or DER; server_certificate optional:
    without it the endpoint's own certificate is taken, which encrypts but does not authenticate the
    server); username/password: a user name token ("" = anonymous); publishing_interval_ms: the
    subscription's publishing and sampling interval [ms]; timeout_s: per request [s];
    watchdog_s: the connection check period [s]; reconnect back-off [s]."""

    endpoint: str = "opc.tcp://localhost:4840"
    speed_node_id: str = ""
    tool_node_id: str = ""
    security: str = "None"
    certificate: str = ""
    private_key: str = ""
    server_certificate: str = ""
    username: str = ""
    password: str = ""
    publishing_interval_ms: float = 50.0
    timeout_s: float = 4.0
    watchdog_s: float = 1.0
    reconnect_backoff_min_s: float = 0.5
    reconnect_backoff_max_s: float = 30.0

    def __post_init__(self):
        url = urllib.parse.urlsplit(self.endpoint)
        if url.scheme != "opc.tcp" or not url.hostname:
            raise ValueError(f"endpoint: expected opc.tcp://host:port[/path], got {self.endpoint!r}")
        if self.speed_node_id:
            parse_node_id(self.speed_node_id, "speed_node_id")
        if self.tool_node_id and self.tool_node_id != "none":
            parse_node_id(self.tool_node_id, "tool_node_id")
        if self.security not in SECURITY:
            raise ValueError(f"security: one of {', '.join(SECURITY)}; got {self.security!r}")
        if self.security != "None":
            for name in ("certificate", "private_key"):
                if not getattr(self, name):
                    raise ValueError(f"{name}: security {self.security} needs a {name.replace('_', ' ')} file")
        if self.password and not self.username:
            raise ValueError("username: a password is given without a user name")
        for name in ("publishing_interval_ms", "timeout_s", "watchdog_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)!r}")
        Backoff(self.reconnect_backoff_min_s, self.reconnect_backoff_max_s, "reconnect_backoff_min_s/max_s")


def certificate_application_uri(path: str) -> str | None:
    """The URI in the certificate's subjectAltName (OPC UA Part 6 requires the client's application
    URI there), or None."""
    from cryptography import x509

    data = read_regular_file(path, CERTIFICATE_FILE_MAX_BYTES, "certificate")
    cert = x509.load_pem_x509_certificate(data) if b"-----BEGIN" in data else x509.load_der_x509_certificate(data)
    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return None
    uris = san.get_values_for_type(x509.UniformResourceIdentifier)
    return uris[0] if uris else None


class OpcUaBridge:
    """Subscribes on its own thread (an asyncio loop), so the ROS executor never waits on OPC UA.
    start(), stop(). State for diagnostics: `speed_node`, `tool_node` (resolved node ids as text),
    `connections`, `last_error`."""

    def __init__(self, settings: OpcUaSettings, core: BridgeCore, log=None):
        self.s, self.core = settings, core
        self._log = log or (lambda level, text: None)
        self._thread = self._loop = self._task = None
        self._stopping = False
        self.speed_node = self.tool_node = ""
        self.connections = 0
        self.last_error = ""

    def start(self) -> None:
        started = threading.Event()

        def run():
            self._loop = asyncio.new_event_loop()
            self._task = self._loop.create_task(self._run())
            started.set()
            try:
                self._loop.run_until_complete(self._task)
            except asyncio.CancelledError:
                pass
            finally:
                self._loop.close()

        self._thread = threading.Thread(target=run, name="opcua_bridge", daemon=True)
        self._thread.start()
        started.wait()

    def stop(self, timeout: float = 5.0) -> None:
        self._stopping = True
        if self._loop is not None and not self._loop.is_closed():
            try:
                self._loop.call_soon_threadsafe(self._task.cancel)
            except RuntimeError:  # the loop closed meanwhile
                pass
        if self._thread is not None:
            self._thread.join(timeout)

    async def _run(self) -> None:
        backoff = Backoff(self.s.reconnect_backoff_min_s, self.s.reconnect_backoff_max_s)
        while not self._stopping:
            try:
                await self._session(backoff)
            except asyncio.CancelledError:
                raise
            except Exception as exc:  # noqa: BLE001 - every failure is reported, then retried
                reason = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
                self.last_error = cap_text(reason)
                self.core.on_connection_error(f"{self.s.endpoint}: {reason}")
                self._log("error", cap_text(f"OPC UA: {reason}"))
            await asyncio.sleep(backoff.next())

    async def _client(self):
        from asyncua import Client, ua
        from asyncua.crypto import security_policies

        s = self.s
        client = Client(s.endpoint, timeout=s.timeout_s, watchdog_intervall=s.watchdog_s)
        client.application_uri = DEFAULT_APPLICATION_URI
        if s.security == "Basic256Sha256":
            for name in ("certificate", "private_key", "server_certificate"):  # before asyncua opens them
                if getattr(s, name):
                    try:
                        check_regular_file(getattr(s, name), CERTIFICATE_FILE_MAX_BYTES, name.replace("_", " "))
                    except InputFileError as exc:
                        raise ValueError(f"{name}: {exc}") from None
            # The client's application URI must be the one in its certificate (Part 4, 5.6.2).
            client.application_uri = certificate_application_uri(s.certificate) or DEFAULT_APPLICATION_URI
            await client.set_security(security_policies.SecurityPolicyBasic256Sha256, s.certificate, s.private_key,
                                      server_certificate=s.server_certificate or None,
                                      mode=ua.MessageSecurityMode.SignAndEncrypt)
        if s.username:
            client.set_user(s.username)
            client.set_password(s.password)
        return client

    async def _session(self, backoff: Backoff) -> None:
        from asyncua import ua

        client = await self._client()
        lost = asyncio.Event()

        async def on_lost(exc):
            lost.set()

        client.connection_lost_callback = on_lost
        try:
            await client.connect()
        except Exception as exc:
            raise ConnectionError(_describe_connect_error(exc)) from None
        try:
            speed = await self._resolve(client, self.s.speed_node_id, "speed_node_id", "CncSpindleList", "ActSpeed")
            tool = None
            if self.s.tool_node_id != "none":
                tool = await self._resolve(client, self.s.tool_node_id, "tool_node_id", "CncChannelList", "ToolId",
                                           optional=not self.s.tool_node_id)
            self.speed_node = speed.nodeid.to_string()
            self.tool_node = tool.nodeid.to_string() if tool is not None else ""
            handler = _Handler(self.core, speed.nodeid, tool.nodeid if tool is not None else None, lost)
            sub = await client.create_subscription(self.s.publishing_interval_ms, handler)
            requests = [_monitor_request(n, 100 + k, self.s.publishing_interval_ms)
                        for k, n in enumerate([speed] + ([tool] if tool is not None else []))]
            results = await sub.create_monitored_items(requests)
            for res, field, text in zip(results, ("speed_node_id", "tool_node_id"), (self.speed_node, self.tool_node)):
                if isinstance(res, ua.StatusCode):
                    raise ValueError(f"{field}: the server refused to monitor {text}: {res.name}")
            self.connections += 1
            self.core.on_connected(f"{self.s.endpoint} speed {self.speed_node}"
                                   + (f" tool {self.tool_node}" if self.tool_node else " (no tool node)"))
            backoff.reset()
            await lost.wait()
            raise ConnectionError("connection to the server lost")
        finally:
            client.connection_lost_callback = None
            try:
                # stop(): a short goodbye, so a server that stopped answering cannot hold SIGINT
                await asyncio.wait_for(client.disconnect(), timeout=0.2 if self._stopping else 1.0)
            except BaseException:  # noqa: BLE001 - the server may be gone; never mask the cause
                client.disconnect_socket()

    async def _resolve(self, client, text: str, field: str, folder: str, variable: str, optional: bool = False):
        """The Variable node for `text`, or the OPC 40502 default; ValueError naming `field`."""
        from asyncua import ua

        if text:
            spec = parse_node_id(text, field)
            ns = spec.namespace_index
            if spec.namespace_uri is not None:
                try:
                    ns = await client.get_namespace_index(spec.namespace_uri)
                except ValueError:
                    raise ValueError(f"{field}: {text}: the server has no namespace {spec.namespace_uri!r}") from None
            node = client.get_node(ua.NodeId(spec.identifier, ns))  # the identifier's type sets the kind
            try:
                cls = await node.read_node_class()
            except ua.UaStatusCodeError as exc:
                raise ValueError(f"{field}: {text}: the server has no such node ({type(exc).__name__})") from None
            if cls != ua.NodeClass.Variable:
                raise ValueError(f"{field}: {text} is a {cls.name}, not a Variable")
            return node
        default = f"Objects/CncInterface/{folder}/<first>/{variable} (OPC 40502)"
        try:
            idx = await client.get_namespace_index(CNC_NAMESPACE_URI)
            listing = await client.nodes.objects.get_child([f"{idx}:CncInterface", f"{idx}:{folder}"])
            for child in await listing.get_children(refs=ua.ObjectIds.HierarchicalReferences,
                                                    nodeclassmask=ua.NodeClass.Object):
                try:
                    return await child.get_child(f"{idx}:{variable}")
                except ua.UaStatusCodeError:
                    continue
        except (ValueError, ua.UaStatusCodeError):
            pass
        if optional:
            return None
        raise ValueError(f"{field}: empty, and the server has no {default} in namespace {CNC_NAMESPACE_URI}; "
                         f"set {field} to the server's node id")


def _monitor_request(node, handle: int, interval_ms: float):
    from asyncua import ua

    rv = ua.ReadValueId(NodeId=node.nodeid, AttributeId=ua.AttributeIds.Value)
    params = ua.MonitoringParameters(ClientHandle=handle, SamplingInterval=interval_ms, QueueSize=1,
                                     DiscardOldest=True,
                                     Filter=ua.DataChangeFilter(Trigger=ua.DataChangeTrigger.StatusValueTimestamp))
    return ua.MonitoredItemCreateRequest(ItemToMonitor=rv, MonitoringMode=ua.MonitoringMode.Reporting,
                                         RequestedParameters=params)


def _describe_connect_error(exc: Exception) -> str:
    text = f"{type(exc).__name__}: {exc}".strip().rstrip(":")
    if "BadUserAccessDenied" in text or "BadIdentityToken" in text:
        return f"user {text} (check username/password)"
    if "BadSecurity" in text or "BadCertificate" in text:
        return f"security {text} (check security, certificate, private_key, server_certificate)"
    return f"cannot connect: {text}"


# The Variant types a reading may have (OPC UA Part 6, 5.1.2). Speed: the numeric ones (OPC 40502's
# ActSpeed is a Double); tool: the integer ones (ToolId is a UInt32), an integral Float/Double, or a
# String (an integer-valued one such as "12" or "T12" is a tool number, any other a tool asset id).
# Everything else (Boolean, ByteString, DateTime, LocalizedText, ..., and arrays of any type) is
# refused with a WARN naming the type and the node id: float(True) would be a speed of 1 rev/min.
INTEGER_TYPES = ("SByte", "Byte", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
SPEED_TYPES = INTEGER_TYPES + ("Float", "Double")
TOOL_TYPES = SPEED_TYPES + ("String",)


def variant_type_problem(variant, allowed: tuple, field: str, node_id: str) -> str:
    """Why a Variant is no reading for `field` ("" when it is one of `allowed` and not an array)."""
    vtype = getattr(getattr(variant, "VariantType", None), "name", type(getattr(variant, "Value", None)).__name__)
    if getattr(variant, "is_array", False) or isinstance(getattr(variant, "Value", None), (list, tuple)):
        return f"{field} {node_id}: an array of {vtype} is not a reading (expected one {'/'.join(allowed[-3:])})"
    if vtype not in allowed:
        what = "a speed" if field == "speed_node_id" else "the tool"
        return f"{field} {node_id}: a {vtype} is not a reading of {what} (accepted: {', '.join(allowed)})"
    return ""


class _Handler:
    """asyncua subscription callbacks (run on the bridge's loop) -> BridgeCore, after the Variant type
    check above (the value rules, e.g. the speed limits, are BridgeCore's)."""

    def __init__(self, core: BridgeCore, speed_id, tool_id, lost: asyncio.Event):
        self.core, self.speed_id, self.tool_id, self.lost = core, speed_id, tool_id, lost
        self._names = {speed_id: speed_id.to_string(), tool_id: tool_id.to_string() if tool_id is not None else ""}

    def datachange_notification(self, node, val, data) -> None:
        dv = data.monitored_item.Value
        good = dv is None or dv.StatusCode is None or dv.StatusCode.is_good()
        variant = getattr(dv, "Value", None)
        if node.nodeid == self.speed_id:
            where = f"speed_node_id {self._names[self.speed_id]}"
            if not good or val is None:
                self.core.on_speed(None, unavailable=True)
            elif problem := variant_type_problem(variant, SPEED_TYPES, "speed_node_id", self._names[self.speed_id]):
                self.core.refuse("speed", problem)
            else:
                self.core.on_speed(val, where=where)
        elif node.nodeid == self.tool_id:
            if not good or val is None:
                self.core.on_tool(unavailable=True)
            elif problem := variant_type_problem(variant, TOOL_TYPES, "tool_node_id", self._names[self.tool_id]):
                self.core.refuse("tool", problem)
            elif isinstance(val, str) and not val.strip().lstrip("Tt").isdigit():
                self.core.on_tool(asset_id=val)  # a tool identifier rather than a number
            else:
                self.core.on_tool(number=val)

    def status_change_notification(self, status) -> None:
        code = getattr(status, "Status", None)
        if code is not None and not code.is_good():
            self.lost.set()
