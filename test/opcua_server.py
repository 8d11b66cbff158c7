"""A real asyncua OPC UA server for the tests and the benchmark (not a test module), on 127.0.0.1 at
a free port, run by an asyncio loop on a thread of its own, with an OPC 40502-style layout:

  Objects/CncInterface                      (namespace http://opcfoundation.org/UA/CNC)
    CncSpindleList/Spindle_S1/ActSpeed      Double, rev/min; CmdSpeed beside it
    CncChannelList/Channel_1/ToolId         UInt32, 0 = no tool
  and vendor-style string node ids ns=<vendor>;s=/Channel/Spindle/actSpeed, s=/Channel/State/actTNumber
  that carry the same values.

`pad_namespaces` registers extra namespaces first, so the CNC namespace index differs between two
servers (what a restart may do). `secure=(cert_path, key_path)` offers only Basic256Sha256
SignAndEncrypt; `users={name: password}` requires a user name token.
"""
from __future__ import annotations

import asyncio
import socket
import threading

from asyncua import Server, ua
from asyncua.crypto.permission_rules import User, UserRole

CNC_URI = "http://opcfoundation.org/UA/CNC"
VENDOR_URI = "urn:test:vendor"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Users:
    def __init__(self, users: dict):
        self.users = users

    def get_user(self, iserver, username=None, password=None, certificate=None):
        if username is not None and self.users.get(username) == password:
            return User(role=UserRole.User, name=username)
        return None  # refused: BadUserAccessDenied


class CncServer:
    """init() (slow: loads the standard address space) / start() / stop(); set_speed(rpm),
    set_tool(number) write both the 40502 and the vendor nodes; `endpoint`; node id texts in
    `vendor_speed_id`, `vendor_tool_id`."""

    def __init__(self, port: int | None = None, pad_namespaces: int = 0, secure=None, users=None):
        self.port = port or free_port()
        self.endpoint = f"opc.tcp://127.0.0.1:{self.port}/cnc"
        self.pad, self.secure, self.users = pad_namespaces, secure, users
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="cnc_server", daemon=True)
        self._thread.start()
        self.server = None
        self.nodes = {}

    def _call(self, coro, timeout: float = 30.0):
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(timeout)

    def init(self) -> "CncServer":
        self._call(self._init())
        return self

    async def _init(self) -> None:
        server = Server(user_manager=_Users(self.users) if self.users else None)
        await server.init()
        server.set_endpoint(self.endpoint)
        server.set_server_name("rotor_dynamics_ros test CNC")
        if self.secure:
            server.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt])
            await server.load_certificate(self.secure[0])
            await server.load_private_key(self.secure[1])
        else:
            server.set_security_policy([ua.SecurityPolicyType.NoSecurity])
        if self.users:
            server.set_identity_tokens([ua.UserNameIdentityToken])
        for k in range(self.pad):
            await server.register_namespace(f"urn:test:padding:{k}")
        cnc = await server.register_namespace(CNC_URI)
        vendor = await server.register_namespace(VENDOR_URI)
        objects = server.nodes.objects
        iface = await objects.add_object(ua.NodeId("CncInterface", cnc), ua.QualifiedName("CncInterface", cnc))
        spindles = await iface.add_object(ua.NodeId("CncSpindleList", cnc), ua.QualifiedName("CncSpindleList", cnc))
        channels = await iface.add_object(ua.NodeId("CncChannelList", cnc), ua.QualifiedName("CncChannelList", cnc))
        s1 = await spindles.add_object(ua.NodeId("Spindle_S1", cnc), ua.QualifiedName("Spindle_S1", cnc))
        ch1 = await channels.add_object(ua.NodeId("Channel_1", cnc), ua.QualifiedName("Channel_1", cnc))
        n = self.nodes
        n["act"] = await s1.add_variable(ua.NodeId("Spindle_S1.ActSpeed", cnc), ua.QualifiedName("ActSpeed", cnc),
                                         ua.Variant(0.0, ua.VariantType.Double))
        n["cmd"] = await s1.add_variable(ua.NodeId("Spindle_S1.CmdSpeed", cnc), ua.QualifiedName("CmdSpeed", cnc),
                                         ua.Variant(0.0, ua.VariantType.Double))
        n["tool"] = await ch1.add_variable(ua.NodeId("Channel_1.ToolId", cnc), ua.QualifiedName("ToolId", cnc),
                                           ua.Variant(0, ua.VariantType.UInt32))
        vend = await objects.add_object(ua.NodeId("/Channel", vendor), ua.QualifiedName("Channel", vendor))
        n["v_speed"] = await vend.add_variable(ua.NodeId("/Channel/Spindle/actSpeed", vendor),
                                               ua.QualifiedName("actSpeed", vendor), ua.Variant(0.0, ua.VariantType.Double))
        n["v_tool"] = await vend.add_variable(ua.NodeId("/Channel/State/actTNumber", vendor),
                                              ua.QualifiedName("actTNumber", vendor), ua.Variant(0, ua.VariantType.UInt32))
        # Nodes of DataType Number that take a value of any type (asyncua then trusts the write), for
        # the tests of a server that sends what it should not: a Boolean, a ByteString, an array ...
        for key, path in (("any_speed", "/Hostile/speed"), ("any_tool", "/Hostile/tool")):
            n[key] = await vend.add_variable(ua.NodeId(path, vendor), ua.QualifiedName(path.rsplit("/", 1)[1], vendor),
                                             ua.Variant(None, ua.VariantType.Null),
                                             datatype=ua.NodeId(ua.ObjectIds.Number))
        self.any_speed_id, self.any_tool_id = f"ns={vendor};s=/Hostile/speed", f"ns={vendor};s=/Hostile/tool"
        self.vendor_speed_id = f"ns={vendor};s=/Channel/Spindle/actSpeed"
        self.vendor_tool_id = f"ns={vendor};s=/Channel/State/actTNumber"
        self.cnc_index = cnc
        self.server = server

    def start(self) -> "CncServer":
        if self.server is None:
            self.init()
        self._call(self.server.start())
        return self

    def kill(self) -> None:
        """Close the listening socket and every connection at once, as a crashed server process would
        (the full stop() waits up to 1 s for asyncua's clock task)."""
        if self.server is not None and self.server.bserver is not None:
            self._call(self.server.bserver.stop())

    def stop(self) -> None:
        if self.server is not None:
            self._call(self.server.stop())
            self.server = None

    def close(self) -> None:
        self.stop()
        self._call(self._cancel_rest())  # what the server left (sessions of killed connections)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(5.0)

    @staticmethod
    async def _cancel_rest() -> None:
        rest = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for t in rest:
            t.cancel()
        await asyncio.gather(*rest, return_exceptions=True)

    async def _write(self, keys, value, vtype) -> None:
        for k in keys:
            await self.nodes[k].write_value(ua.Variant(value, vtype))

    def set_speed(self, rpm: float) -> None:
        self._call(self._write(("act", "v_speed"), float(rpm), ua.VariantType.Double))

    def set_tool(self, number: int) -> None:
        self._call(self._write(("tool", "v_tool"), int(number), ua.VariantType.UInt32))

    def set_any(self, key: str, value, vtype) -> None:
        """Write `value` as a Variant of `vtype` (any type, an array too) to the node "any_speed" or
        "any_tool" (node ids `any_speed_id`, `any_tool_id`). The value is cleared first by a Bad write
        (the server then holds Null), since asyncua refuses a write of another type than the present
        value's."""
        async def write():
            await self.nodes[key].write_value(ua.DataValue(ua.Variant(None, ua.VariantType.Null),
                                                           StatusCode=ua.StatusCode(ua.StatusCodes.BadWaitingForInitialData)))
            await self.nodes[key].write_value(ua.Variant(value, vtype))

        self._call(write())

    def set_speed_bad(self) -> None:
        """ActSpeed with a Bad status (the controller cannot read it)."""
        dv = ua.DataValue(ua.Variant(0.0, ua.VariantType.Double), StatusCode=ua.StatusCode(ua.StatusCodes.BadNoCommunication))
        self._call(self.nodes["act"].write_value(dv))
