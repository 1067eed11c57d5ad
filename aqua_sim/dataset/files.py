"""The dataset's binary files and bookkeeping: deterministic ``.npz`` bytes, the depth and mask
layers, ``SHA256SUMS``, the lock on ``OUT`` and JPEG frames. Bytes are a pure function of the
content (no time stamps), so a resumed dataset is byte for byte the one an uninterrupted run
makes. Names and records of the layout are in :mod:`aqua_sim.dataset.format`; every write goes
through :mod:`aqua_sim.io`.
"""

from __future__ import annotations

import hashlib
import io
import os
import zipfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from aqua_sim.dataset.format import (
    DEPTH_MAX_M,
    DEPTH_UNIT_M,
    LOCK_FILE,
    OWNED_ENTRIES,
    DatasetError,
)
from aqua_sim.io import write_bytes

_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)  # fixed member time stamp: npz bytes depend on content only


def remove_stale_temporaries(out_dir: Path) -> int:
    """Delete ``.*.tmp`` files a killed run left under ``out_dir``; returns how many."""
    removed = 0
    for entry in OWNED_ENTRIES + ("",):
        folder = out_dir / entry
        if not folder.is_dir():
            continue
        pattern = ".*.tmp" if entry == "" else "**/.*.tmp"
        for tmp in folder.glob(pattern):
            if tmp.is_file():
                tmp.unlink(missing_ok=True)
                removed += 1
    return removed


# -- checksums -------------------------------------------------------------------------------


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def checksums_text(out_dir: Path, paths: Iterable[Path]) -> str:
    """``sha256sum`` lines (digest, two spaces, path relative to ``out_dir``), sorted by path."""
    names = sorted(Path(p).relative_to(out_dir).as_posix() for p in paths)
    return "".join(f"{file_sha256(out_dir / name)}  {name}\n" for name in names)


def read_checksums(path: Path) -> dict[str, str]:
    """``{relative path: hex digest}`` of a ``sha256sum`` listing; ValueError names a bad line."""
    entries = {}
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        digest, sep, name = line.partition("  ")
        hex_digest = len(digest) == 64 and all(c in "0123456789abcdef" for c in digest)
        if not sep or not name or not hex_digest:
            raise ValueError(f"line {number} is not '<sha256>  <path>': {line[:80]!r}")
        entries[name] = digest
    return entries


# -- npz with deterministic bytes -----------------------------------------------------------


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """A compressed ``.npz`` (readable by ``np.load``) whose bytes depend on the arrays only.

    ``np.savez_compressed`` stamps each member with the current time; this writes the same
    format with a fixed stamp, so re-rendering a clip reproduces its file exactly.
    """
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for key, value in arrays.items():
            array = np.asarray(value)
            if array.dtype == object:
                raise TypeError(f"npz array {key!r} has dtype object")
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            with zf.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.ascontiguousarray(array), allow_pickle=False)
    return buf.getvalue()


def write_npz(dest: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """Write :func:`npz_bytes` of ``arrays`` to ``dest`` atomically."""
    write_bytes(dest, npz_bytes(arrays))


def read_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


# -- extra layers: depth and robot mask -----------------------------------------------------


def encode_layers(depth_m: list[np.ndarray] | None, mask: list[np.ndarray] | None) -> dict:
    """Arrays for ``layers/<clip>.npz``: depth as 16-bit PNGs in millimetres, mask as bits.

    ``depth_png`` is every frame's PNG, concatenated; frame i is
    ``depth_png[depth_png_offsets[i]:depth_png_offsets[i + 1]]``. ``mask_bits`` is
    ``np.packbits`` of the (N, H, W) boolean mask, row-major, with the shape in ``mask_shape``.
    Use :func:`decode_layers` to read them back.
    """
    import cv2

    out: dict[str, np.ndarray] = {}
    if depth_m is not None:
        chunks, offsets = [], [0]
        for frame in depth_m:
            mm = np.round(
                np.clip(np.nan_to_num(frame, nan=DEPTH_MAX_M, posinf=DEPTH_MAX_M), 0.0, DEPTH_MAX_M)
                / DEPTH_UNIT_M
            ).astype(np.uint16)
            ok, png = cv2.imencode(".png", mm, [cv2.IMWRITE_PNG_COMPRESSION, 6])
            if not ok:
                raise RuntimeError("OpenCV could not encode a depth frame as PNG")
            chunks.append(png.ravel())
            offsets.append(offsets[-1] + png.size)
        out["depth_png"] = np.concatenate(chunks).astype(np.uint8)
        out["depth_png_offsets"] = np.asarray(offsets, dtype=np.int64)
        out["depth_unit_m"] = np.float64(DEPTH_UNIT_M)
    if mask is not None:
        stack = np.stack([np.asarray(m, dtype=bool) for m in mask])
        out["mask_bits"] = np.packbits(stack.ravel())
        out["mask_shape"] = np.asarray(stack.shape, dtype=np.int64)
    return out


def decode_layers(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """A layers npz as ``{"depth_m": (N, H, W) float32, "mask": (N, H, W) bool}`` (as present)."""
    import cv2

    data = read_npz(path)
    out = {}
    if "depth_png" in data:
        png, offsets = data["depth_png"], data["depth_png_offsets"]
        bounds = zip(offsets[:-1], offsets[1:], strict=True)
        frames = [cv2.imdecode(png[a:b], cv2.IMREAD_UNCHANGED) for a, b in bounds]
        out["depth_m"] = np.stack(frames).astype(np.float32) * np.float32(data["depth_unit_m"])
    if "mask_bits" in data:
        shape = tuple(int(s) for s in data["mask_shape"])
        bits = np.unpackbits(data["mask_bits"], count=int(np.prod(shape)))
        out["mask"] = bits.reshape(shape).astype(bool)
    return out


# -- exclusive use of OUT -------------------------------------------------------------------


class LockedError(DatasetError):
    """Another run holds the dataset folder."""


class OutputLock:
    """An exclusive ``flock`` on ``OUT/.generate.lock``: two runs never write one dataset.

    The kernel drops the lock when the holder dies, so a killed run never blocks the next one.
    """

    def __init__(self, out_dir: Path):
        self.path = out_dir / LOCK_FILE
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        import fcntl

        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
                os.close(fd)
                raise LockedError(
                    f"{self.path.parent}: another 'aqua-sim generate' (pid {holder}) is writing "
                    "this dataset; wait for it to finish or choose another --out"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)  # locked a file its holder unlinked on the way out: take the new one
        self._fd = fd
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, str(os.getpid()).encode(), 0)
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            # Unlinked while still held: a run that opens the name now makes a new file and
            # locks that, and this run is only closing. The lock is not part of the dataset.
            self.path.unlink(missing_ok=True)
            os.close(self._fd)
            self._fd = None


def encode_jpeg(rgb: np.ndarray, quality: int = 95) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("OpenCV could not encode a frame as JPEG")
    return buf.tobytes()
