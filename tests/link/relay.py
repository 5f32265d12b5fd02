"""A lossy UDP relay on loopback: ground <-> relay <-> vehicle, dropping datagrams each way."""

from __future__ import annotations

import contextlib
import random
import selectors
import socket
import threading


class LossyRelay:
    """Forwards datagrams between one ground and one vehicle port, dropping `loss` of each way."""

    def __init__(self, vehicle_port: int, loss: float, seed: int = 0) -> None:
        self.loss = loss
        self._rng = random.Random(seed)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self._vehicle = ("127.0.0.1", vehicle_port)
        self._ground: tuple[str, int] | None = None
        self._stop = threading.Event()
        self.passed = self.dropped = 0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self.front, selectors.EVENT_READ)
        sel.register(self.back, selectors.EVENT_READ)
        while not self._stop.is_set():
            for key, _ in sel.select(0.05):
                try:
                    data, addr = key.fileobj.recvfrom(65536)
                except OSError:
                    continue
                if key.fileobj is self.front:
                    self._ground = addr
                    dest, out = self._vehicle, self.back
                else:
                    if self._ground is None:
                        continue
                    dest, out = self._ground, self.front
                if self._rng.random() < self.loss:
                    self.dropped += 1
                    continue
                self.passed += 1
                with contextlib.suppress(OSError):
                    out.sendto(data, dest)
        sel.close()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.front.close()
        self.back.close()
