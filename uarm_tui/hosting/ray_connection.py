"""The one way this project reaches Ray, for a sweep's tasks and for a run's actors.

``address=None`` starts a new local Ray of our own (even where a ``ray start``
cluster runs) and a watchdog, so its processes die with this one even on
``SIGKILL``; ``"auto"``/``HOST:PORT`` joins a running cluster and
``ray://HOST:PORT`` goes through the Ray Client. An already initialised Ray
session (a test fixture, a notebook) is used as it is and left running. Every
failure to import or reach Ray is one line (:class:`~uarm_tui.errors.UarmError`).
"""

from __future__ import annotations

import logging
from typing import Any

from uarm_tui.errors import UarmError, install_hint

RAY_INSTALL = install_hint("ray")
RAY_CLIENT_INSTALL = f"{RAY_INSTALL}; its ray[client] has the Ray Client"
LOCAL_RAY = "local"  # ray.init's address for a new local Ray, even where a cluster runs


def import_ray(address: str | None = None) -> Any:
    """Ray, or one line saying which extra installs what ``address`` needs."""
    try:
        import ray
    except ImportError:
        raise UarmError(f"--ray needs Ray, which is not installed here: {RAY_INSTALL}") from None
    if address is not None and address.startswith("ray://"):
        try:
            import grpc  # noqa: F401  (what ray[client] adds to Ray)
        except ImportError:
            raise UarmError(f"--ray {address} needs the Ray Client, which is not installed here: {RAY_CLIENT_INSTALL}") from None
    return ray


class RayConnection:
    """One connection to Ray. :meth:`connect` (idempotent) returns ``(ray, owned)``;
    then ``workers`` is the cluster's CPU count and ``cluster`` says which Ray it is
    (``purpose``: what a new local Ray was started for). :meth:`close` shuts down a
    Ray this connection started and stops its watchdog."""

    def __init__(self, address: str | None, num_cpus: int | None = None, purpose: str = "this sweep") -> None:
        self.address = address
        self.num_cpus = num_cpus  # a new local Ray's CPUs (None: Ray counts them)
        self.purpose = purpose
        self.workers = 0  # known once connected
        self.cluster = ""
        self._ray: Any = None
        self._owned = False
        self._watchdog: Any = None

    def connect(self) -> tuple[Any, bool]:
        if self._ray is not None:
            return self._ray, self._owned
        ray = import_ray(self.address)
        if ray.is_initialized():
            self._ray, self._owned = ray, False
            self._describe("the Ray session already running in this process")
            return ray, False
        kwargs: dict[str, Any] = {"logging_level": logging.ERROR, "log_to_driver": False}
        if self.address is None:  # a local Ray of our own; a cluster keeps its own settings
            kwargs["include_dashboard"] = False
            if self.num_cpus is not None:
                kwargs["num_cpus"] = self.num_cpus
        try:
            context = ray.init(address=self.address or LOCAL_RAY, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = self.address or "local Ray"
            raise UarmError(f"cannot start or reach Ray: {' '.join(str(exc).split())[:200]}", where) from None
        self._ray, self._owned = ray, True
        if self.address is None:
            import os

            from uarm_tui.hosting import watchdog

            self._watchdog = watchdog.start(os.getpid())  # its processes die with ours, even on SIGKILL
            self._describe(f"a new local Ray started for {self.purpose}")
        elif self.address.startswith("ray://"):
            self._describe(f"the Ray cluster at {self.address} (Ray Client)")
        else:
            info = getattr(context, "address_info", None) or {}
            self._describe(f"the Ray cluster at {info.get('gcs_address') or info.get('address') or self.address}")
        return ray, True

    def _describe(self, where: str) -> None:
        self.workers = max(1, int(self._ray.cluster_resources().get("CPU", 1)))
        from uarm_tui.numbers import plural

        self.cluster = f"{where}, {plural(self.workers, 'CPU')}"

    def close(self) -> None:
        """Shut down a Ray this connection started (a no-op otherwise, and when never connected)."""
        if self._ray is not None and self._owned:
            self._ray.shutdown()
        self._ray, self._owned = None, False
        if self._watchdog is not None:
            from uarm_tui.hosting import watchdog

            watchdog.stop(self._watchdog)
            self._watchdog = None
