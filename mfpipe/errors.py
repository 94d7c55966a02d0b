"""mfpipe's own errors: each says what is wrong in words a user can act on."""

from __future__ import annotations


class MfpipeError(Exception):
    """Base of every error mfpipe raises on purpose (the CLI prints it without a traceback)."""


class PipelineError(MfpipeError):
    """A pipeline that does not validate; ``issues`` holds one ``path.to.field: message`` each."""

    def __init__(self, source: str, issues: list[str]) -> None:
        self.source = source
        self.issues = issues
        super().__init__(f"{source}: invalid pipeline\n" + "\n".join(f"  {i}" for i in issues))


class SceneError(MfpipeError):
    """Scene data that cannot be turned into geometry (missing file, not a mesh, empty scene)."""


class BackendUnavailable(MfpipeError):
    """A backend that cannot start here; the message says why and what to install."""


class OutputError(MfpipeError):
    """An output path that cannot be written (missing folder, no permission)."""
