"""The UART register bridge's protocol (the board top of :mod:`hdl.rtl.bridge`) and
:class:`SerialBus`, the firmware driver's register bus over it. No Amaranth: a host
talks to a board with this alone.

8N1, addresses and data big-endian:

==========================  ===============================================
host -> board               board -> host
==========================  ===============================================
``'W' A1 A0 D3 D2 D1 D0``   ``R``: the AXI4-Lite BRESP (0 OKAY, 2 SLVERR)
``'R' A1 A0``               ``R D3 D2 D1 D0``: RRESP and the data
any other byte              ignored (a way to resynchronise)
==========================  ===============================================

A command not completed within :data:`COMMAND_TIMEOUT` clock cycles of its last byte
is dropped.
"""

from .errors import MbaError
from .regmap import GLOBAL_ADDR

__all__ = ["CMD_WRITE", "CMD_READ", "COMMAND_TIMEOUT", "GLOBAL_STATUS", "DEFAULT_BAUD",
           "SerialBus"]

CMD_WRITE = ord("W")
CMD_READ = ord("R")
#: Clock cycles after which an unfinished command is dropped.
COMMAND_TIMEOUT = 1 << 16
#: The coprocessor's global STATUS register (:data:`~.regmap.GLOBAL_REGISTERS`).
GLOBAL_STATUS = GLOBAL_ADDR["STATUS"]
#: The board top's bit rate unless it is built for another (``hdl.rtl.board.BoardTop``).
DEFAULT_BAUD = 115200


class SerialBus:
    """The register-bus interface of the firmware's driver (``read``, ``write``,
    ``wait_idle``) over the UART bridge: pass any byte stream with ``write(bytes)``
    and ``read(n)`` (a ``serial.Serial``, say).

    ``wait_idle`` polls the coprocessor's global STATUS until no decoder is busy.
    """

    def __init__(self, stream, *, status_addr=None):
        self.stream = stream
        self.status_addr = GLOBAL_STATUS if status_addr is None else status_addr

    def _recv(self, n, what):
        data = self.stream.read(n)
        if len(data) != n:
            raise MbaError(f"{what} got {len(data)} of {n} reply bytes")
        return data

    def write(self, addr, data, strb=0xF):
        if strb != 0xF:
            raise MbaError("the UART bridge writes whole words only")
        self.stream.write(bytes([CMD_WRITE]) + addr.to_bytes(2, "big")
                          + (data & 0xFFFFFFFF).to_bytes(4, "big"))
        return self._recv(1, f"a write of 0x{addr:04X}")[0]

    def read(self, addr):
        self.stream.write(bytes([CMD_READ]) + addr.to_bytes(2, "big"))
        r = self._recv(5, f"a read of 0x{addr:04X}")
        return int.from_bytes(r[1:], "big"), r[0]

    def wait_idle(self):
        while True:
            status, resp = self.read(self.status_addr)
            if resp or not status >> 16:
                return
