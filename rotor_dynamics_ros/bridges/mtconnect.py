"""MTConnect documents (ROS-free): MTConnectDevices (/probe) -> the spindle's data items, and
MTConnectStreams (/current, /sample) -> header and observations. The HTTP side: mtconnect_http.py.

Sources: the MTConnect Standard, Part 2 (Devices: components, DataItem type/subType/category),
Part 3 (Streams: Header instanceId/firstSequence/nextSequence/lastSequence, observations named by
dataItemId, the value UNAVAILABLE); cppagent's REST API (MTConnectError with errorCode OUT_OF_RANGE
for a `from` outside the buffer).

Hostile input: documents are parsed with defusedxml, which refuses entity declarations (the
"billion laughs" bomb, quadratic blow-up) and external entities/DTDs instead of expanding them, after a
size check. Namespaces differ between 1.x and 2.x (urn:mtconnect.org:MTConnectStreams:1.3, :2.0, ...),
so every element is matched on its local name only.
"""
from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET

import defusedxml
import defusedxml.ElementTree as DET

from ..numerics.limits import cap_text

DEFAULT_MAX_DOCUMENT_BYTES = 4 * 1024 * 1024
SPEED_TYPES = ("ROTARY_VELOCITY", "SPINDLE_SPEED")  # SPINDLE_SPEED: deprecated since 1.2, still served
TOOL_NUMBER_TYPES = ("TOOL_NUMBER",)
TOOL_ASSET_TYPES = ("TOOL_ASSET_ID", "TOOL_ID")     # TOOL_ID: deprecated since 1.2
_CONTAINERS = {"DataItems", "Components", "Compositions", "References", "Configuration", "Description"}


class MTConnectDocumentError(ValueError):
    """A document that cannot be used: malformed, refused (entities), too large, or of the wrong kind."""


@dataclasses.dataclass(frozen=True)
class AgentError:
    """One error of an MTConnectError document: `code` (errorCode, e.g. OUT_OF_RANGE), `message` (the
    agent's text, capped), `parameter` (the query parameter it names: QueryParameter@name in 2.6+, or
    the quoted word that starts cppagent's text, "'from' must be greater than 17"; "" if none) and
    `maximum` (QueryParameter/Maximum, or the N of "must be less than N" minus one; None if none)."""

    code: str
    message: str
    parameter: str = ""
    maximum: int | None = None


class MTConnectAgentError(MTConnectDocumentError):
    """An MTConnectError document from the agent; `errors`: its AgentError entries; `codes`: their
    errorCode values (e.g. OUT_OF_RANGE); `header`: its Header (or None)."""

    def __init__(self, message: str, errors: tuple, header=None):
        super().__init__(cap_text(message))
        self.errors, self.header = tuple(errors), header
        self.codes = tuple(e.code for e in self.errors)

    def names(self, code: str, parameter: str) -> bool:
        """True when one of the errors has this code and names this query parameter."""
        return any(e.code == code and e.parameter == parameter for e in self.errors)


@dataclasses.dataclass(frozen=True)
class Header:
    """A document Header. Sequence numbers are agent buffer positions; instance_id changes when the
    agent restarts (its sequence numbers then start again)."""

    instance_id: int
    first_sequence: int | None = None
    next_sequence: int | None = None
    last_sequence: int | None = None
    buffer_size: int | None = None
    version: str = ""


@dataclasses.dataclass(frozen=True)
class DataItem:
    """A DataItem of /probe and the component that holds it (component: the element's local name,
    e.g. Rotary, Spindle, Path)."""

    id: str
    type: str
    sub_type: str
    category: str
    name: str
    units: str
    component: str
    component_id: str
    component_name: str
    device: str
    rotary_mode_spindle: bool = False  # the component's ROTARY_MODE is constrained to SPINDLE


@dataclasses.dataclass(frozen=True)
class Devices:
    header: Header
    devices: tuple       # device names (uuid when unnamed), in document order
    data_items: tuple    # DataItem, in document order


@dataclasses.dataclass(frozen=True)
class SpindleItems:
    """The data items a bridge follows (None: not served). speed is in rev/min."""

    device: str
    speed: DataItem | None
    tool_number: DataItem | None
    tool_asset: DataItem | None

    @property
    def ids(self) -> frozenset:
        return frozenset(d.id for d in (self.speed, self.tool_number, self.tool_asset) if d is not None)


@dataclasses.dataclass(frozen=True)
class Observation:
    """One observation: value None means UNAVAILABLE; timestamp as sent (ISO 8601 text)."""

    data_item_id: str
    sequence: int
    timestamp: str
    value: str | None
    element: str = ""


@dataclasses.dataclass(frozen=True)
class Streams:
    header: Header
    observations: tuple  # Observation, by increasing sequence

    def latest(self, data_item_id: str, after: int = -1) -> Observation | None:
        """The observation of `data_item_id` with the highest sequence > after, or None."""
        best = None
        for o in self.observations:
            if o.data_item_id == data_item_id and o.sequence > after and (best is None or o.sequence > best.sequence):
                best = o
        return best


def _local(tag) -> str:
    return tag.rpartition("}")[2] if isinstance(tag, str) else ""


def parse_xml(data: bytes, what: str = "document", max_bytes: int = DEFAULT_MAX_DOCUMENT_BYTES) -> ET.Element:
    """The root element of `data`, parsed safely; MTConnectDocumentError naming `what` when the
    document is larger than max_bytes, declares entities, or is not well-formed XML."""
    if len(data) > max_bytes:
        raise MTConnectDocumentError(f"{what}: document of {len(data)} bytes refused: larger than "
                                     f"max_document_bytes={max_bytes}")
    try:
        return DET.fromstring(data, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    except defusedxml.DefusedXmlException as exc:
        raise MTConnectDocumentError(f"{what}: refused, the document declares XML entities or external "
                                     f"references ({type(exc).__name__}); entity expansion is off") from None
    except ET.ParseError as exc:
        raise MTConnectDocumentError(f"{what}: malformed XML ({exc})") from None


def _int(attrs: dict, key: str, what: str, required: bool = False) -> int | None:
    text = attrs.get(key)
    if text is None or text == "":
        if required:
            raise MTConnectDocumentError(f"{what}: Header has no {key}")
        return None
    try:
        return int(text)
    except ValueError:
        raise MTConnectDocumentError(f"{what}: Header {key}={text!r} is not an integer") from None


def _header(root: ET.Element, what: str, streams: bool) -> Header:
    h = next((e for e in root if _local(e.tag) == "Header"), None)
    if h is None:
        raise MTConnectDocumentError(f"{what}: {_local(root.tag)} has no Header")
    a = h.attrib
    return Header(instance_id=_int(a, "instanceId", what, required=True),
                  first_sequence=_int(a, "firstSequence", what, required=streams),
                  next_sequence=_int(a, "nextSequence", what, required=streams),
                  last_sequence=_int(a, "lastSequence", what, required=streams),
                  buffer_size=_int(a, "bufferSize", what), version=a.get("version", ""))


# MTConnect 2.6+ writes one element per error (cppagent's rest_sink/error.cpp), each with an errorCode
# attribute and an ErrorMessage child; 1.x to 2.5 an <Error errorCode="...">text</Error> (inside
# <Errors> from 1.1 on). The element name gives the code when an agent leaves the attribute out.
ERROR_ELEMENTS = {"AssetNotFound": "ASSET_NOT_FOUND", "InternalError": "INTERNAL_ERROR",
                  "InvalidRequest": "INVALID_REQUEST", "InvalidURI": "INVALID_URI",
                  "InvalidXPath": "INVALID_XPATH", "NoDevice": "NO_DEVICE", "OutOfRange": "OUT_OF_RANGE",
                  "QueryError": "QUERY_ERROR", "TooMany": "TOO_MANY", "Unauthorized": "UNAUTHORIZED",
                  "Unsupported": "UNSUPPORTED", "InvalidParameterValue": "INVALID_PARAMETER_VALUE",
                  "InvalidQueryParameter": "INVALID_QUERY_PARAMETER", "Error": ""}
_QUOTED_PARAMETER = re.compile(r"^'(\w+)'")
_LESS_THAN = re.compile(r"must be less than (or equal to )?(\d+)")
_MAX_ERRORS = 16  # entries read from one document (an agent sends one; the text is capped anyway)


def _child_text(elem: ET.Element, name: str) -> str | None:
    child = next((c for c in elem if _local(c.tag) == name), None)
    return None if child is None else (child.text or "").strip()


def _agent_error(elem: ET.Element) -> AgentError:
    name = _local(elem.tag)
    code = cap_text(elem.get("errorCode") or ERROR_ELEMENTS.get(name) or name, 64)
    message = _child_text(elem, "ErrorMessage")
    if message is None:
        message = (elem.text or "").strip()
    message = cap_text(message)
    parameter, maximum = "", None
    query = next((c for c in elem if _local(c.tag) == "QueryParameter"), None)
    if query is not None:
        parameter = cap_text(query.get("name", ""), 64)
        text = _child_text(query, "Maximum")
        if text is not None and text.isdigit() and len(text) < 20:
            maximum = int(text)
    if not parameter and (m := _QUOTED_PARAMETER.match(message)):
        parameter = m[1]
    if maximum is None and (m := _LESS_THAN.search(message)) and len(m[2]) < 20:
        maximum = int(m[2]) - (0 if m[1] else 1)
    return AgentError(code=code, message=message, parameter=parameter, maximum=maximum)


def _raise_if_error(root: ET.Element, what: str) -> None:
    """MTConnectAgentError for an MTConnectError document, of any schema version: the errors are the
    elements under <Errors> (or the root, 1.0) that carry an errorCode or are named after one."""
    if _local(root.tag) != "MTConnectError":
        return
    containers = [root] + [e for e in root if _local(e.tag) == "Errors"]
    errors = [_agent_error(e) for c in containers for e in c
              if _local(e.tag) not in ("Header", "Errors") and (e.get("errorCode") is not None
                                                               or _local(e.tag) in ERROR_ELEMENTS)][:_MAX_ERRORS]
    text = "; ".join(f"{e.code or '?'}: {e.message}" for e in errors) or "an MTConnectError without errors"
    try:
        header = _header(root, what, streams=False)
    except MTConnectDocumentError:
        header = None
    raise MTConnectAgentError(f"{what}: agent error: {text}", tuple(errors), header)


def parse_devices(data: bytes, max_bytes: int = DEFAULT_MAX_DOCUMENT_BYTES, what: str = "/probe") -> Devices:
    """An MTConnectDevices document -> Devices (every DataItem with its component and device)."""
    root = parse_xml(data, what, max_bytes)
    _raise_if_error(root, what)
    if _local(root.tag) != "MTConnectDevices":
        raise MTConnectDocumentError(f"{what}: expected MTConnectDevices, got {_local(root.tag)}")
    header = _header(root, what, streams=False)
    devices, items = [], []
    container = next((e for e in root if _local(e.tag) == "Devices"), None)
    for dev in (container if container is not None else ()):
        if _local(dev.tag) not in ("Device", "Agent"):
            continue
        dev_name = dev.get("name") or dev.get("uuid") or dev.get("id", "")
        devices.append(dev_name)
        # Depth-first with the nearest enclosing component: a DataItem belongs to the component
        # whose <DataItems> holds it.
        stack = [(dev, dev)]
        while stack:
            elem, comp = stack.pop()
            children = list(elem)
            if _local(elem.tag) == "DataItems":
                spindle_mode = any(_local(d.tag) == "DataItem" and d.get("type") == "ROTARY_MODE" and
                                   [(v.text or "").strip() for v in d.iter() if _local(v.tag) == "Value"] == ["SPINDLE"]
                                   for d in children)
                for d in children:
                    if _local(d.tag) == "DataItem" and d.get("id"):
                        items.append(DataItem(
                            id=d.get("id"), type=d.get("type", ""), sub_type=d.get("subType", ""),
                            category=d.get("category", ""), name=d.get("name", ""), units=d.get("units", ""),
                            component=_local(comp.tag), component_id=comp.get("id", ""),
                            component_name=comp.get("name", ""), device=dev_name,
                            rotary_mode_spindle=spindle_mode))
                continue
            for child in reversed(children):  # reversed: pop() then visits them in document order
                name = _local(child.tag)
                stack.append((child, comp if name in _CONTAINERS else child))
    return Devices(header=header, devices=tuple(devices), data_items=tuple(items))


def _speed_rank(d: DataItem) -> int | None:
    """Lower is better; None: not a spindle speed. The actual speed only (not COMMANDED/PROGRAMMED,
    nor SPINDLE_SPEED's OVERRIDE, a percentage)."""
    if d.type == "ROTARY_VELOCITY" and d.sub_type in ("ACTUAL", ""):
        kind = 0
    elif d.type == "SPINDLE_SPEED" and d.sub_type in ("ACTUAL", ""):
        kind = 1
    else:
        return None
    # Where: a Spindle component (1.x) or a Rotary whose ROTARY_MODE is fixed to SPINDLE first; a
    # component called spindle next; any other Rotary (e.g. a rotary table) last.
    label = f"{d.component_id} {d.component_name}".lower()
    if d.component == "Spindle" or d.rotary_mode_spindle:
        where = 0
    elif "spindle" in label:
        where = 1
    elif d.component == "Rotary":
        where = 2
    else:
        where = 3
    return where * 2 + kind


def _describe(d: DataItem) -> str:
    return f"{d.id} ({d.type}{'/' + d.sub_type if d.sub_type else ''} on {d.component} " \
           f"{d.component_name or d.component_id})"


def _pick(items, wanted: str, field: str, types: tuple) -> DataItem | None:
    if not wanted:
        return None
    for d in items:
        if wanted in (d.id, d.name):
            if d.type not in types:
                raise ValueError(f"{field}: data item {wanted!r} is a {d.type}, expected one of {', '.join(types)}")
            return d
    raise ValueError(f"{field}: no data item with id or name {wanted!r} in /probe "
                     f"(of type {'/'.join(types)}: {', '.join(d.id for d in items if d.type in types) or 'none'})")


def find_spindle_items(devices: Devices, device: str = "", component: str = "", speed_data_item: str = "",
                       tool_data_item: str = "", tool_asset_data_item: str = "") -> SpindleItems:
    """The spindle speed, tool number and tool asset data items of one device.

    Empty arguments are found from /probe: the device serving a spindle speed (ValueError naming
    `device` when several do), the best-ranked actual spindle speed (a tie between components is
    ValueError naming `component`), the first TOOL_NUMBER and TOOL_ASSET_ID (or TOOL_ID) of the
    device. `component` (id or name) limits the search to one component; a data item argument (id
    or name) picks that item. ValueError when the device serves no spindle speed at all.
    """
    items = devices.data_items
    if device:
        if device not in devices.devices:
            raise ValueError(f"device: no device {device!r} in /probe (devices: {', '.join(devices.devices) or 'none'})")
        items = tuple(d for d in items if d.device == device)
    elif speed_data_item:
        items = tuple(d for d in items if d.device == _pick(items, speed_data_item, "speed_data_item", SPEED_TYPES).device)
    else:
        serving = sorted({d.device for d in items if _speed_rank(d) is not None}, key=devices.devices.index)
        if len(serving) > 1:
            raise ValueError(f"device: several devices serve a spindle speed ({', '.join(serving)}); set device")
        if serving:
            items = tuple(d for d in items if d.device == serving[0])
    dev_name = items[0].device if items else device
    speed = _pick(items, speed_data_item, "speed_data_item", SPEED_TYPES)
    if speed is None:
        pool = [d for d in items if component in ("", d.component_id, d.component_name)]
        if component and not pool:
            comps = sorted({d.component_id for d in items})
            raise ValueError(f"component: no component with id or name {component!r} in device {dev_name!r} "
                             f"(components: {', '.join(comps) or 'none'})")
        ranked = sorted((r, i, d) for i, d in enumerate(pool) if (r := _speed_rank(d)) is not None)
        if not ranked:
            raise ValueError(f"{'component' if component else 'device'}: no ROTARY_VELOCITY (subType ACTUAL) "
                             f"or SPINDLE_SPEED data item in {component or dev_name!r}")
        best = ranked[0][0]
        tied = [d for r, _, d in ranked if r == best]
        if len({d.component_id for d in tied}) > 1:
            raise ValueError("component: several components serve an actual spindle speed ("
                             + "; ".join(_describe(d) for d in tied) + "); set component or speed_data_item")
        speed = tied[0]
    tool = _pick(items, tool_data_item, "tool_data_item", TOOL_NUMBER_TYPES) or next(
        (d for d in items if d.type in TOOL_NUMBER_TYPES), None)
    asset = _pick(items, tool_asset_data_item, "tool_asset_data_item", TOOL_ASSET_TYPES) or next(
        (d for t in TOOL_ASSET_TYPES for d in items if d.type == t), None)
    return SpindleItems(device=dev_name, speed=speed, tool_number=tool, tool_asset=asset)


def parse_streams(data: bytes, max_bytes: int = DEFAULT_MAX_DOCUMENT_BYTES, what: str = "/sample") -> Streams:
    """An MTConnectStreams document -> Streams (Samples and Events observations carrying a
    dataItemId; Condition entries are skipped). MTConnectAgentError for an MTConnectError document."""
    root = parse_xml(data, what, max_bytes)
    _raise_if_error(root, what)
    if _local(root.tag) != "MTConnectStreams":
        raise MTConnectDocumentError(f"{what}: expected MTConnectStreams, got {_local(root.tag)}")
    header = _header(root, what, streams=True)
    obs = []
    for group in root.iter():
        if _local(group.tag) not in ("Samples", "Events"):
            continue
        for o in group:
            item_id = o.get("dataItemId")
            if not item_id:
                continue
            try:
                seq = int(o.get("sequence", ""))
            except ValueError:
                raise MTConnectDocumentError(f"{what}: observation of {item_id!r} has sequence "
                                             f"{o.get('sequence')!r}, not an integer") from None
            text = (o.text or "").strip()
            obs.append(Observation(data_item_id=item_id, sequence=seq, timestamp=o.get("timestamp", ""),
                                   value=None if text == "UNAVAILABLE" else text, element=_local(o.tag)))
    obs.sort(key=lambda o: o.sequence)
    return Streams(header=header, observations=tuple(obs))
