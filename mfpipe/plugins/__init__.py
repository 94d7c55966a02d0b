"""Backend registry: backends are plugins found through the entry-point group `mfpipe.backends`.

The two built-in ones (moderngl, warp) register the same way a third-party one would. Nothing is
selected or started on import; `create` starts the first backend of a preference list that can.
A preference is a name, optionally with a device: ``warp:cuda``, ``warp:cpu``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points

from mfpipe.errors import BackendUnavailable
from mfpipe.plugins.driver import Backend

GROUP = "mfpipe.backends"


@functools.cache
def _entry_points() -> tuple[EntryPoint, ...]:
    """The group's entry points, read once per process: reading them scans every installed
    distribution's metadata, which every Renderer's open would otherwise pay twice."""
    return tuple(entry_points(group=GROUP))


def _registered() -> dict[str, EntryPoint]:
    """Registered backends by name (not yet imported)."""
    return {ep.name: ep for ep in _entry_points()}


def registered_names() -> list[str]:
    """The names of the registered backends, sorted (nothing imported)."""
    return sorted(_registered())


def parse_spec(spec: str) -> tuple[str, str | None]:
    """'warp:cuda' -> ('warp', 'cuda'); 'moderngl' -> ('moderngl', None)."""
    name, _, device = spec.partition(":")
    return name.strip(), device.strip() or None


@dataclass(frozen=True)
class BackendStatus:
    """Whether a backend can start here, and if not, why."""

    name: str
    available: bool
    reason: str
    runs_on: str = ""
    """What it renders with here (driver, device) when available."""


def status(specs: list[str] | None = None) -> list[BackendStatus]:
    """Availability of the given (default: all registered) backends, with reasons."""
    found = _registered()
    out = []
    for spec in specs or sorted(found):
        name, device = parse_spec(spec)
        if name not in found:
            known = ", ".join(sorted(found)) or "none"
            out.append(BackendStatus(spec, False, f"not registered (registered: {known})"))
            continue
        runs_on = ""
        try:
            backend = found[name].load()
            reason = backend.unavailable_reason(device=device)
            if reason is None:
                runs_on = backend.runs_on(device=device)
        except Exception as exc:  # a plugin that cannot even import is unavailable, not fatal
            reason = f"cannot be loaded: {type(exc).__name__}: {exc}"
        out.append(BackendStatus(spec, reason is None, reason or "ready", runs_on))
    return out


def create(preferences: str | list[str]) -> Backend:
    """An instance of the first backend in preferences that can start; else a clear error."""
    specs = [preferences] if isinstance(preferences, str) else list(preferences)
    tried = status(specs)
    for entry in tried:
        if entry.available:
            name, device = parse_spec(entry.name)
            return _registered()[name].load()(device=device)
    lines = "\n".join(f"  {s.name}: {s.reason}" for s in tried)
    raise BackendUnavailable(f"no backend of {', '.join(specs)} can start here:\n{lines}")


__all__ = ["Backend", "BackendStatus", "create", "parse_spec", "registered_names", "status"]
