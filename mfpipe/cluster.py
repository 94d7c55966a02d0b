"""One way to name a Dask scheduler, for `mfpipe render` and `mfpipe accuracy`: local[:N] or an
address.

``local`` is a LocalCluster of LOCAL_WORKERS one-thread worker processes on this machine,
``local:N`` one of N; anything else is the address of a running scheduler (tcp://host:8786),
checked by Dask's own handshake before it is used, so a port where something else listens is
refused in one line instead of failing deep inside Dask or hanging.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

from mfpipe.errors import MfpipeError
from mfpipe.extras import needs

if TYPE_CHECKING:
    from distributed import Client

LOCAL_WORKERS = 2
"""Worker processes of a plain `local`."""
CONNECT_SECONDS = 5.0
"""How long a scheduler address may take to connect and answer who it is."""
FORMS = "local, local:N (N >= 1 worker processes here) or an address such as tcp://host:8786"
"""The forms a scheduler name takes, as an error message lists them."""


class SchedulerError(MfpipeError):
    """A scheduler name that names none: a bad local:N, or an address where no scheduler is."""


@dataclass(frozen=True)
class Scheduler:
    """A named scheduler: a LocalCluster of `workers` processes (address None), or an address."""

    address: str | None
    workers: int = LOCAL_WORKERS

    def __str__(self) -> str:
        """The name it was given by (local:N for a LocalCluster)."""
        return self.address or f"local:{self.workers}"


def parse_scheduler(text: str | Scheduler) -> Scheduler:
    """'local' -> 2 local workers, 'local:3' -> 3, anything else -> that address."""
    if isinstance(text, Scheduler):
        return text
    name = text.strip()
    if not name:
        raise SchedulerError(f"scheduler {text!r}: empty; give {FORMS}")
    kind, _, count = name.partition(":")
    if kind != "local":
        return Scheduler(name)
    if not count:
        return Scheduler(None)
    if not count.isdigit() or int(count) < 1:
        raise SchedulerError(f"scheduler {text!r}: {count!r} is no worker count; give {FORMS}")
    return Scheduler(None, int(count))


async def _identity(address: str) -> dict:
    """What the server at address says it is, through Dask's own handshake and `identity`."""
    from distributed.comm import connect

    comm = await asyncio.wait_for(connect(address, timeout=CONNECT_SECONDS), CONNECT_SECONDS)
    try:
        await asyncio.wait_for(comm.write({"op": "identity"}), CONNECT_SECONDS)
        return await asyncio.wait_for(comm.read(), CONNECT_SECONDS)
    finally:
        comm.abort()


def check_scheduler(address: str) -> None:
    """Raise SchedulerError unless a Dask scheduler answers at address: a port where something
    else listens would otherwise fail deep inside Dask (e.g. allocating exabytes for the
    length its first bytes seem to give) or hang."""
    try:
        reply = asyncio.run(_identity(address))
    except Exception as exc:  # whatever a server that is not Dask's makes Dask's reader do
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SchedulerError(
            f"scheduler {address}: no Dask scheduler answers there ({reason[:120]})"
        ) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise SchedulerError(f"scheduler {address}: a Dask {kind} answers there, not a scheduler")


def checked(text: str | Scheduler) -> Scheduler:
    """The scheduler named, parsed and (an address) checked: what a command line does first."""
    spec = parse_scheduler(text)
    if spec.address is not None:
        check_scheduler(spec.address)
    return spec


@contextmanager
def client(scheduler: str | Scheduler) -> Iterator[Client]:
    """A Dask client of the named scheduler (a LocalCluster started and closed here)."""
    with needs("study", "a Dask scheduler"):
        from dask.distributed import Client, LocalCluster

    spec = parse_scheduler(scheduler)
    if spec.address is not None:
        check_scheduler(spec.address)
        with Client(spec.address) as connected:
            yield connected
        return
    with (
        LocalCluster(
            n_workers=spec.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # a free port: never "8787 is already in use"
            silence_logs=logging.CRITICAL,  # a worker's heartbeat as the cluster closes
        ) as cluster,
        Client(cluster) as connected,
    ):
        yield connected
