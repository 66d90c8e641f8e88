"""A run streamed live to Foxglove: ``foxglove-sdk``'s WebSocket server on the loopback
interface, with the very channels and payloads of the MCAP (``/ppc/step``, ``/ppc/events`` and
the standard ROS 2 topics of ``sinks/ros_topics.py``: ROS 2 message definitions, CDR), so
that a layout made for a recording shows the live run too. Open Foxglove, *Open connection*,
*Foxglove WebSocket*, the URL ``FoxgloveSink.url`` prints.

The server is started when the sink is made (so that its URL can be shown before the run),
the channels are advertised at ``begin``, which then waits (at most ``wait`` seconds) for a
client to subscribe to ``/ppc/step``: a client that connects later misses the steps before
(a live stream keeps no history; pace the run with ``run --realtime``; ``/tf_static`` and
the arm's markers are sent again with each block for such a client). ``end`` waits
``linger`` seconds for the last messages to leave and stops the server.
"""

from __future__ import annotations

import threading
import time
from typing import Optional

import numpy as np
from foxglove.websocket import ChannelView, Client, ServerListener

import foxglove

from ..simulation.prepare import RunSetup
from ..simulation.results import Event, RunResult
from .mcap_codec import (
    EVENT_SCHEMA,
    EVENT_SCHEMA_NAME,
    EVENT_TOPIC,
    STEP_SCHEMA,
    STEP_SCHEMA_NAME,
    STEP_TOPIC,
    encode_event,
    encode_steps,
    time_ns,
)
from .ros_topics import RosTopics

__all__ = ["FoxgloveSink", "HOST", "DEFAULT_PORT"]

#: Loopback only: the stream is for this machine (forward the port to see it elsewhere).
HOST = "127.0.0.1"
#: Foxglove's default WebSocket port.
DEFAULT_PORT = 8765
#: Messages the server buffers per client (it drops the oldest beyond): a block of steps goes
#: out at once, five messages a step, so this holds a dozen blocks (some 20 MB at most).
BACKLOG = 1 << 16


class _Subscribed(ServerListener):
    """Sets ``event`` when a client subscribes to ``topic``."""

    def __init__(self, topic: str):
        self.topic = topic
        self.event = threading.Event()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        if channel.topic == self.topic:
            self.event.set()


class _Channels:
    """The part of ``mcap.writer.Writer`` that ``RosTopics`` uses, onto Foxglove channels."""

    def __init__(self, context: foxglove.Context):
        self.context = context
        self.schemas: list[foxglove.Schema] = []
        self.channels: list[foxglove.Channel] = []

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        self.schemas.append(foxglove.Schema(name=name, encoding=encoding, data=data))
        return len(self.schemas) - 1

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        self.channels.append(foxglove.Channel(topic, schema=self.schemas[schema_id], message_encoding=message_encoding,
                                              context=self.context))
        return len(self.channels) - 1

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int) -> None:
        self.channels[channel_id].log(data, log_time=log_time)

    def add_block(self, channel_id: int, log_times: np.ndarray, payloads: np.ndarray) -> None:
        channel = self.channels[channel_id]
        for ns, row in zip(log_times.tolist(), payloads):
            channel.log(row.tobytes(), log_time=ns)

    def close(self) -> None:
        for channel in self.channels:
            channel.close()


class FoxgloveSink:
    """Streams a run to Foxglove clients over a WebSocket on ``127.0.0.1:port`` (0: a free
    port; ``port`` holds the one in use)."""

    def __init__(self, port: int = DEFAULT_PORT, *, wait: float = 0.0, linger: float = 1.0):
        self.wait = wait
        self.linger = linger
        self.context = foxglove.Context()
        self.listener = _Subscribed(STEP_TOPIC)
        self.server: Optional[foxglove.WebSocketServer] = foxglove.start_server(
            name="ppc-mujoco", host=HOST, port=port, context=self.context, server_listener=self.listener,
            message_backlog_size=BACKLOG)
        self.port = int(self.server.port)
        self._channels: Optional[_Channels] = None

    @property
    def url(self) -> str:
        return f"ws://{HOST}:{self.port}"

    def begin(self, ctx: RunSetup) -> None:
        ch = self._channels = _Channels(self.context)
        self._step = ch.register_channel(STEP_TOPIC, "cdr", ch.register_schema(STEP_SCHEMA_NAME, "ros2msg", STEP_SCHEMA.encode()))
        self._event = ch.register_channel(EVENT_TOPIC, "cdr",
                                          ch.register_schema(EVENT_SCHEMA_NAME, "ros2msg", EVENT_SCHEMA.encode()))
        self._ros = RosTopics(ch, ctx)
        if self.wait > 0:
            self.listener.event.wait(self.wait)

    def write(self, block: dict[str, np.ndarray]) -> None:
        assert self._channels is not None
        stamps = time_ns(block["t"])
        if len(stamps):
            self._ros.repeat_static(int(stamps[0]))
        self._channels.add_block(self._step, stamps, encode_steps(block))
        for group in self._ros.messages(block, stamps):
            self._channels.add_block(group.channel_id, group.log_times, group.payloads)

    def event(self, ev: Event) -> None:
        assert self._channels is not None
        ns = int(time_ns(np.asarray(ev.t)))
        self._channels.add_message(self._event, ns, encode_event(ev), ns, 0)

    def end(self, result: RunResult) -> None:
        if self.linger > 0:
            time.sleep(self.linger)  # the server sends on threads of its own: let the last messages go
        self.close()

    def abort(self) -> None:
        self.close()

    def close(self) -> None:
        """Close the channels and stop the server (again: nothing)."""
        if self._channels is not None:
            self._channels.close()
            self._channels = None
        if self.server is not None:
            self.server.stop()
            self.server = None
