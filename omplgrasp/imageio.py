"""Reading camera images and bitmaps, and making them gray.

Images are read only in formats whose size Pillow reads from the header
(:data:`HEADER_FORMATS`), so that an image larger than ``max_pixels`` is
refused before it is decoded (a guard against decompression bombs).
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings

import cv2
import numpy as np

from .errors import SceneError
from .settings.messages import file_problem

__all__ = [
    "DEFAULT_MAX_PIXELS",
    "HEADER_FORMATS",
    "header_info",
    "header_size",
    "read_image",
    "to_gray8",
    "over_background",
]

DEFAULT_MAX_PIXELS = 64_000_000

#: Formats (Pillow's names) read: Pillow reads their size from the header
#: and OpenCV, which decodes them, tells them by the same signature.  Others
#: (Radiance HDR, PFM, PAM, EXR, ... that only OpenCV reads) are refused
#: before decoding, as their size cannot be checked first.
HEADER_FORMATS = {
    "PNG": "PNG",
    "JPEG": "JPEG",
    "MPO": "JPEG",
    "TIFF": "TIFF",
    "BMP": "BMP",
    "DIB": "BMP",
    "PPM": "PPM/PGM",
    "WEBP": "WebP",
    "JPEG2000": "JPEG 2000",
    "SUN": "Sun raster",
    "GIF": "GIF",
    "AVIF": "AVIF",
}
_FORMAT_NAMES = ", ".join(dict.fromkeys(HEADER_FORMATS.values()))


def header_info(path: str) -> tuple[str | None, tuple[int, int] | None]:
    """``(format, (width, height))`` from the image file's header, without decoding the pixels.

    Pillow reads headers lazily.  A PNG header Pillow refuses (zero size) is
    read here.

    Parameters
    ----------
    path : str
        The image file.

    Returns
    -------
    format : str or None
        Pillow's name of the format; None when Pillow does not know it.
    size : (width, height) or None
        None when Pillow does not know the format, or when the file has the
        signature of a format of :data:`HEADER_FORMATS` but a header Pillow
        cannot read (cut short or corrupt).

    Raises
    ------
    PIL.Image.DecompressionBombError
        Sizes beyond Pillow's own decompression bomb limit.
    """
    from PIL import Image

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                return im.format, tuple(im.size)
    except Image.DecompressionBombError:
        raise
    except Exception:  # Pillow refuses the header (zero size, cut short) or does not know the format
        with open(path, "rb") as f:
            head = f.read(24)
        if len(head) == 24 and head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
            return "PNG", (int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big"))
        return _signature_format(head[:16]), None


def _signature_format(prefix: bytes) -> str | None:
    """The format of :data:`HEADER_FORMATS` whose signature (Pillow's own test) ``prefix``
    starts with, or None."""
    from PIL import Image

    Image.init()
    for name in HEADER_FORMATS:
        accept = Image.OPEN.get(name, (None, None))[1]
        try:
            if accept is not None and accept(prefix):
                return name
        except Exception:  # a test that wants more bytes than a cut-short file has
            continue
    return None


def header_size(path: str) -> tuple[int, int] | None:
    """``(width, height)`` from the image file's header (see :func:`header_info`), or None.

    Parameters
    ----------
    path : str
        The image file.

    Returns
    -------
    (width, height) or None
        None when Pillow does not know the format.
    """
    return header_info(path)[1]


@contextlib.contextmanager
def _silent_fd2():
    """File descriptor 2 points at the null device meanwhile (restored after,
    also when the body raises): the C decoders OpenCV uses (libpng "Not enough
    image data", libjpeg, libtiff) print to it directly, bypassing Python and
    OpenCV's log level.  Other threads' stderr is muted meanwhile too.  Without
    a usable fd 2 or null device, nothing is redirected."""
    try:
        sys.stderr.flush()
    except (AttributeError, OSError, ValueError):
        pass
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        try:
            null = os.open(os.devnull, os.O_WRONLY)
        except OSError:
            yield
            return
        try:
            os.dup2(null, 2)
        finally:
            os.close(null)
        try:
            yield
        finally:
            os.dup2(saved, 2)
    finally:
        os.close(saved)


def read_image(
    path: str | os.PathLike, *, max_pixels: int = DEFAULT_MAX_PIXELS, key: str = "scene.image"
) -> np.ndarray:
    """Read a PNG/JPEG/TIFF/... image as it is stored (gray or colour, 8 or 16 bit).

    The size is read from the file's header first, so an image of more than
    ``max_pixels`` pixels is refused before it is decoded (a guard against
    decompression bombs); a format whose header Pillow does not read (not in
    :data:`HEADER_FORMATS`) is refused before decoding too.

    Parameters
    ----------
    path : str or path-like
        The image file.
    max_pixels : int
        A larger image is refused.
    key : str
        The config key the file came from, named in every error.

    Returns
    -------
    array
        ``cv2.imdecode`` with ``IMREAD_UNCHANGED``: ``(H, W)`` or
        ``(H, W, 3 | 4)`` (BGR, BGRA), uint8 or uint16.

    Raises
    ------
    SceneError
        A missing, empty, too large, unknown, truncated or damaged file.
    """
    from PIL import Image

    path = os.fspath(path)
    problem = file_problem(path)
    if problem is not None:
        raise SceneError(f"{key}: {path!r} {problem}")
    if os.path.getsize(path) == 0:
        raise SceneError(f"{key}: {path!r} is an empty file (zero size)")
    too_big = f"more than scene.max_pixels ({max_pixels}); downscale it or raise the limit"
    try:
        fmt, size = header_info(path)
    except Image.DecompressionBombError:
        limit = 2 * Image.MAX_IMAGE_PIXELS
        raise SceneError(f"{key}: {path!r} has more than {limit} pixels, {too_big}") from None
    if size is None and fmt in HEADER_FORMATS:
        raise SceneError(
            f"{key}: cannot decode {path!r}: a truncated or corrupt {HEADER_FORMATS[fmt]} image (its "
            "header, which gives its size, cannot be read); save or export it again"
        )
    if size is None or fmt not in HEADER_FORMATS:
        seen = f" (a {fmt} file)" if fmt else ""
        raise SceneError(
            f"{key}: cannot decode {path!r}{seen}: not an image format whose size is read before "
            f"decoding; supported: {_FORMAT_NAMES}; convert it to PNG"
        )
    w, h = size
    if w * h == 0:
        raise SceneError(f"{key}: {path!r} has zero size ({w}x{h})")
    if w * h > max_pixels:
        raise SceneError(f"{key}: {path!r} is {w}x{h} pixels, {too_big}")
    data = np.fromfile(path, np.uint8)
    log = cv2.utils.logging
    level = log.getLogLevel()
    log.setLogLevel(log.LOG_LEVEL_SILENT)  # a broken file is reported below, in one line
    try:
        with _silent_fd2():  # libpng & co. write their own errors to fd 2
            img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    finally:
        log.setLogLevel(level)
    if img is None or img.size == 0:
        raise SceneError(
            f"{key}: cannot decode {path!r} as an image ({_FORMAT_NAMES}): the file is truncated "
            "or damaged; save or export it again"
        )
    if img.shape[0] * img.shape[1] > max_pixels:
        raise SceneError(f"{key}: {path!r} is {img.shape[1]}x{img.shape[0]} pixels, {too_big}")
    return img


def to_gray8(image: np.ndarray) -> np.ndarray:
    """Gray uint8 from a gray/BGR/BGRA image of 8 or 16 bits (or floats).

    A BGRA image whose alpha varies is first seen over a plain background
    (:func:`over_background`): transparent pixels are background, so objects
    that differ only in alpha are told apart by it.

    Parameters
    ----------
    image : (H, W) or (H, W, 1 | 3 | 4) array
        Gray, BGR or BGRA.

    Returns
    -------
    (H, W) uint8 array
        A uint8 image's gray as it is; other types are stretched from their
        minimum to 0 and their maximum to 255 (all 0 when constant).

    Raises
    ------
    SceneError
        An empty image, or one of another shape.
    """
    img = np.asarray(image)
    if img.size == 0 or img.ndim not in (2, 3):
        raise SceneError(f"scene.image: must be a non-empty 2-D gray or colour image, got shape {img.shape}")
    if img.ndim == 3 and img.shape[2] == 4:
        img = over_background(img)
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[:, :, 0]
        elif img.shape[2] in (3, 4):
            if img.dtype in (np.uint8, np.uint16, np.float32):
                code = cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
                img = cv2.cvtColor(img, code)
            else:  # OpenCV's weights in float64: a cast to float32 would overflow past 3.4e38
                img = img[:, :, :3].astype(np.float64) @ np.array([0.114, 0.587, 0.299])
        else:
            raise SceneError(f"scene.image: {img.shape[2]} channels; expected 1, 3 or 4")
    if img.dtype == np.uint8:
        return img
    f = img.astype(np.float64)
    lo, hi = float(f.min()), float(f.max())
    if hi <= lo:
        return np.zeros(img.shape, np.uint8)
    half_range = hi / 2 - lo / 2  # halves: hi - lo overflows for values near +-1.8e308
    return np.round((f / 2 - lo / 2) * (255.0 / half_range)).astype(np.uint8)


def over_background(bgra: np.ndarray) -> np.ndarray:
    """The BGR image a BGRA image shows over a plain background.

    The background is black when the opaque parts (weighted by alpha) are
    bright on average, white when they are dark, so that what is opaque
    stands out from what is transparent.  An image of uniform alpha (opaque)
    is returned as its colour channels.  The result has the input's dtype;
    full scale is 255 for 8 bits, 65535 for 16 bits, 1 for floats up to 1.

    Parameters
    ----------
    bgra : (H, W, 4) array
        The image.

    Returns
    -------
    (H, W, 3) array
        BGR.
    """
    colour, alpha = bgra[:, :, :3], bgra[:, :, 3]
    if alpha.min() == alpha.max():
        return colour
    if np.issubdtype(bgra.dtype, np.integer):
        full = float(np.iinfo(bgra.dtype).max)
    else:
        full = max(1.0, float(np.nanmax(bgra)))
    a = np.clip(alpha.astype(np.float64) / full, 0.0, 1.0)[:, :, None]
    c = colour.astype(np.float64)
    gray = c @ np.array([0.114, 0.587, 0.299])  # BGR weights
    level = float((gray * a[:, :, 0]).sum() / a.sum())
    background = 0.0 if level >= full / 2 else full
    out = c * a + background * (1.0 - a)
    if np.issubdtype(bgra.dtype, np.integer):
        return np.clip(np.round(out), 0, full).astype(bgra.dtype)
    return out.astype(bgra.dtype)
