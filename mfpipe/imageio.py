"""Writing images: the extension picks the format, every write is atomic, metadata is kept.

.png: 8-bit sRGB; .tif/.tiff: 16-bit sRGB; .exr: 32-bit float linear. A file is written to a
temporary file in the same folder and renamed over the target only when complete, so a failed
or interrupted write never leaves a truncated file behind and an existing file stays intact.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .errors import OutputError

FORMATS = {".png": "uint8", ".tif": "uint16", ".tiff": "uint16", ".exr": "float"}
"""Extension -> OpenImageIO pixel type."""


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """The sRGB opto-electronic transfer function (IEC 61966-2-1) on [0, 1]-clamped values."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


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
    image = np.asarray(image, np.float32)
    if FORMATS[suffix] == "float":
        return image
    out = image.copy()
    out[..., :3] = linear_to_srgb(image[..., :3])
    out[..., 3:] = np.clip(image[..., 3:], 0.0, 1.0)
    return out


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside path (same extension); renamed over path only on success."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent or ".")
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_image(
    path: Path | str, image: np.ndarray, metadata: dict[str, str] | None = None
) -> Path:
    """Write a linear float (H, W, C) image top row first, atomically; returns the path."""
    import OpenImageIO as oiio

    path = Path(path)
    check_output(path)
    suffix = path.suffix.lower()
    pixels = encode(image, suffix)
    height, width, channels = pixels.shape
    spec = oiio.ImageSpec(width, height, channels, FORMATS[suffix])
    spec.attribute("Software", "mfpipe")
    metadata = metadata or {}
    for key, value in metadata.items():
        spec.attribute(f"mfpipe:{key}", str(value))
    spec.attribute("ImageDescription", " ".join(f"{k}={v}" for k, v in metadata.items()))
    if suffix == ".exr":
        spec.attribute("compression", "zip")
    with atomic_path(path) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec):
            raise OutputError(f"{path}: cannot be written: {oiio.geterror()}")
        ok = out.write_image(np.ascontiguousarray(pixels))
        error = out.geterror()
        out.close()
        if not ok:
            raise OutputError(f"{path}: write failed: {error}")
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
