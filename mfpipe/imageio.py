"""Writing images: the extension picks the format, every write is atomic, metadata is kept.

.png: 8-bit sRGB; .jpg/.jpeg/.webp: 8-bit sRGB, lossy at QUALITY, RGB only (JPEG has no
alpha; WebP is written the same way); .tif/.tiff: 16-bit sRGB; .exr: 32-bit float linear;
each file declares its colour space (COLOR_SPACES). A file is written to a temporary file in
the same folder and renamed over the target only when complete, so a failed or interrupted
write never leaves a truncated file behind and an existing file stays intact.
Files carry no time stamp (unless SOURCE_DATE_EPOCH is set), so the same image gives the same
bytes.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mfpipe.errors import OutputError
from mfpipe.srgb import to_srgb

FORMATS = {
    ".png": "uint8",
    ".jpg": "uint8",
    ".jpeg": "uint8",
    ".webp": "uint8",
    ".tif": "uint16",
    ".tiff": "uint16",
    ".exr": "float",
}
"""Extension -> OpenImageIO pixel type."""
LOSSY = {".jpg": "jpeg", ".jpeg": "jpeg", ".webp": "webp"}
"""Lossy extensions -> OpenImageIO's compression name (written at QUALITY, RGB only)."""
QUALITY = 92
"""The quality of lossy files (0..100): no visible artefacts on flat map colours."""

COLOR_SPACES = {"uint8": "sRGB", "uint16": "sRGB", "float": "lin_rec709"}
"""OpenImageIO pixel type -> the colour space the file declares ("oiio:ColorSpace").

OpenImageIO writes sRGB as PNG's sRGB chunk and as TIFF's Exif ColorSpace tag (1 = sRGB),
and a linear Rec.709 EXR as its colorInteropID; reading back, each gives the space's name.
"""


def _timestamp() -> str:
    """The DateTime stored in a file: SOURCE_DATE_EPOCH's (reproducible builds) or none.

    OpenImageIO stamps EXR and TIFF files with the current time unless told otherwise, which
    would make two renders of the same pipeline differ in bytes; the file's mtime keeps when.
    """
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if not epoch.isdigit():
        return ""
    return time.strftime("%Y:%m:%d %H:%M:%S", time.gmtime(int(epoch)))


def check_output(path: Path) -> None:
    """Fail before rendering if path has an unknown extension or its folder is not writable."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        known = ", ".join(sorted(FORMATS))
        raise OutputError(f"{path}: unknown image extension {path.suffix!r} (use {known})")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"{path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: folder {folder} is not writable")
    if path.exists() and (path.is_dir() or not os.access(path, os.W_OK)):
        raise OutputError(f"{path}: exists and cannot be replaced")


def encode(image: np.ndarray, suffix: str) -> np.ndarray:
    """The pixel values as stored: sRGB-encoded colour for 8/16-bit files, linear for EXR."""
    if FORMATS[suffix] == "float":
        return np.asarray(image, np.float32)
    return to_srgb(image)


def _new_file_mode(path: Path) -> int:
    """The permission bits path gets: those of the file it replaces, else 0o666 less the umask."""
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside path (same extension); renamed over path only on success.

    The body writes the temporary file; on success it is flushed to disk, given the mode of
    the file it replaces (or the umask's default) and renamed over path in one step, so a
    reader sees the old file or the new one, never part of one. On any error, or an interrupt,
    the temporary file is removed and path is untouched. Failures of mfpipe's own steps
    (creating, syncing, renaming) are OutputErrors naming path.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=folder)
        os.close(fd)
    except OSError as exc:
        raise OutputError(f"{path}: cannot create a temporary file in {folder}: {exc}") from exc
    tmp = Path(name)
    try:
        yield tmp
        try:
            with open(tmp, "rb+") as handle:
                os.fsync(handle.fileno())
            os.chmod(tmp, _new_file_mode(path))
            os.replace(tmp, path)
        except OSError as exc:
            raise OutputError(f"{path}: cannot be written: {exc}") from exc
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def image_spec(
    path: Path, width: int, height: int, channels: int, metadata: Mapping[str, object]
) -> Any:
    """The OpenImageIO spec of a file of path's format: pixel type, colour space, metadata
    (each value as its str), compression."""
    import OpenImageIO as oiio

    suffix = path.suffix.lower()
    spec = oiio.ImageSpec(width, height, channels, FORMATS[suffix])
    spec.attribute("Software", "mfpipe")
    spec.attribute("oiio:ColorSpace", COLOR_SPACES[FORMATS[suffix]])
    spec.attribute("DateTime", _timestamp())  # "" writes none: same image, same bytes
    for key, value in metadata.items():
        spec.attribute(f"mfpipe:{key}", str(value))
    spec.attribute("ImageDescription", " ".join(f"{k}={v}" for k, v in metadata.items()))
    if suffix == ".exr":
        spec.attribute("compression", "zip")
    if suffix in LOSSY:
        spec.attribute("compression", f"{LOSSY[suffix]}:{QUALITY}")
    return spec


def write_image(
    path: Path | str, image: np.ndarray, metadata: Mapping[str, object] | None = None
) -> Path:
    """Write a linear float (H, W, C) image top row first, atomically; returns the path
    (metadata values are written as their str)."""
    import OpenImageIO as oiio

    path = Path(path)
    check_output(path)
    suffix = path.suffix.lower()
    pixels = encode(image, suffix)
    if suffix in LOSSY:
        pixels = pixels[..., :3]
    height, width, channels = pixels.shape
    spec = image_spec(path, width, height, channels, metadata or {})
    with atomic_path(path) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec):
            raise OutputError(f"{path}: cannot be written: {oiio.geterror()}")
        try:
            ok = out.write_image(np.ascontiguousarray(pixels))
            error = out.geterror()
        except OSError as exc:  # e.g. the disk is full
            raise OutputError(f"{path}: cannot be written: {exc}") from exc
        finally:
            closed = out.close()  # buffered formats write their last bytes here
        if not ok or not closed:
            raise OutputError(f"{path}: write failed: {error or out.geterror() or 'unknown'}")
    return path


def read_image(path: Path | str) -> tuple[np.ndarray, dict[str, str]]:
    """Read an image as float32 (values as stored) and its mfpipe metadata."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise OutputError(f"{path}: cannot be read: {oiio.geterror()}")
    spec = inp.spec()
    pixels = inp.read_image("float")
    inp.close()
    meta = {
        a.name.removeprefix("mfpipe:"): str(a.value)
        for a in spec.extra_attribs
        if a.name.startswith("mfpipe:")
    }
    if not meta:
        description = str(spec.getattribute("ImageDescription") or "")
        meta = dict(part.split("=", 1) for part in description.split() if "=" in part)
    return np.asarray(pixels, np.float32), meta
