"""XsensClient: configure an MTi-3 for the rover and read its MTData2 as ImuSamples."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from ssmr_cli.errors import HandshakeError, SensorTimeoutError
from ssmr_cli.links.client import LinkClient, Receiver
from ssmr_cli.links.framing import PacketError
from ssmr_cli.links.transport import DEFAULT_POLL_S, PacketLink, SerialLike, open_link
from ssmr_cli.links.xbus.codec import (
    XBUS_FRAME,
    Mid,
    MtData2,
    OutputConfiguration,
    XbusMessage,
    error_code,
    rover_output_configuration,
)
from ssmr_cli.model.orientation import quaternion_to_euler
from ssmr_cli.types import ImuSample


def imu_sample(data: MtData2, t_s: float) -> ImuSample | None:
    """An ImuSample (rad, rad/s, m/s² with gravity, sensor frame) from one MTData2, or None
    when it lacks orientation (Euler angles or quaternion), rate of turn or acceleration."""
    gyro, acc = data.rate_of_turn, data.acceleration
    euler = data.euler_deg
    if euler is not None:
        roll, pitch, yaw = (math.radians(a) for a in euler)
    elif (q := data.quaternion) is not None:
        roll, pitch, yaw = (float(a) for a in quaternion_to_euler(*q))
    else:
        return None
    if gyro is None or acc is None:
        return None
    return ImuSample(t_s, roll, pitch, yaw, *gyro, *acc)


class XsensClient(LinkClient):
    """An Xbus client: :meth:`configure` puts the device in Config state, sets the output
    configuration and starts measuring; :meth:`read_sample` returns ImuSamples (``t_s`` is
    the host receive time). Counts lost samples from gaps in the packet counter."""

    def __init__(
        self,
        port: SerialLike,
        *,
        configuration: OutputConfiguration | None = None,
        owns_port: bool = False,
        ack_timeout_s: float = 0.5,
        tries: int = 3,
        timeout_s: float = 0.5,
        poll_s: float = DEFAULT_POLL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(PacketLink(port, XBUS_FRAME, poll_s=poll_s, clock=clock), owns_port)
        self.configuration = configuration or rover_output_configuration()
        #: the configuration the device acknowledged (its 0xC1 reply)
        self.applied: OutputConfiguration | None = None
        self.ack_timeout_s = ack_timeout_s
        self.tries = tries
        self._last_counter: int | None = None
        self._samples = Receiver(
            self._link, self._handle, silence_s=timeout_s, what="IMU sample",
            error=SensorTimeoutError,
        )  # fmt: skip
        self._link.stats.extra.update(malformed=0, incomplete=0, samples_lost=0)

    @classmethod
    def open(cls, url: str, baudrate: int = 115200, **kwargs: Any) -> XsensClient:
        """A client on a port opened by URL; ``close()`` closes it."""
        return cls(open_link(url, baudrate), owns_port=True, **kwargs)

    def configure(self) -> OutputConfiguration:
        """GoToConfig, SetOutputConfiguration, GoToMeasurement; returns the applied
        configuration. Raises :class:`HandshakeError` on an Error reply or no ack."""
        self._link.reset_capture()
        self._request(XbusMessage(Mid.GOTO_CONFIG))
        reply = self._request(self.configuration.to_message())
        try:
            self.applied = OutputConfiguration.from_message(reply)
        except PacketError as exc:
            raise HandshakeError(f"{self.name}: malformed output configuration ack: {exc}") from exc
        self._request(XbusMessage(Mid.GOTO_MEASUREMENT))
        self._samples.items.clear()
        self._samples.restart_silence()
        self._last_counter = None  # the counter restarts with the measurement
        return self.applied

    def _request(self, request: XbusMessage) -> XbusMessage:
        ack_mid = request.mid + 1

        def answer(frame: bytes) -> XbusMessage | None:
            message = self._message(frame)
            if message is not None and (code := error_code(message)) is not None:
                raise HandshakeError(
                    f"{self.name}: the Xsens device answered {_mid_name(request.mid)} "
                    f"with error code {code}"
                )
            return message if message is not None and message.mid == ack_mid else None

        reply = self._link.request(
            request.encode(), answer, tries=self.tries, timeout_s=self.ack_timeout_s
        )
        if reply is None:
            raise HandshakeError(
                f"{self.name}: no {_mid_name(ack_mid)} to {_mid_name(request.mid)} after "
                f"{self.tries} tries of {self.ack_timeout_s:.2f} s; "
                f"{self._link.describe_received()}"
            )
        return reply

    def read_sample(self, timeout: float | None = None) -> ImuSample | None:
        """The next IMU sample, waiting at most ``timeout`` s (None: until one comes).

        None when ``timeout`` ran out; :class:`SensorTimeoutError` when no sample has come
        for ``timeout_s``."""
        return self._samples.next(timeout)

    def _message(self, frame: bytes) -> XbusMessage | None:
        try:
            message = XbusMessage.decode(frame)
        except PacketError:
            self._link.stats.extra["malformed"] += 1
            return None
        if message.mid == Mid.WAKEUP:  # the device stays in Config if we answer in 500 ms
            self._link.write(XbusMessage(Mid.WAKEUP_ACK).encode())
            return None
        return message

    def _handle(self, frame: bytes) -> ImuSample | None:
        message = self._message(frame)
        if message is None or message.mid != Mid.MTDATA2:
            return None
        try:
            data = MtData2.from_message(message)
        except PacketError:
            self._link.stats.extra["malformed"] += 1
            return None
        self._count_gap(data.packet_counter)
        sample = imu_sample(data, self._link.clock())
        if sample is None:
            self._link.stats.extra["incomplete"] += 1
        return sample

    def _count_gap(self, counter: int | None) -> None:
        if counter is None:
            return
        if self._last_counter is not None:
            self._link.stats.extra["samples_lost"] += (counter - self._last_counter - 1) & 0xFFFF
        self._last_counter = counter


def _mid_name(mid: int) -> str:
    try:
        return Mid(mid).name
    except ValueError:
        return f"MID 0x{mid:02x}"
