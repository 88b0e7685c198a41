"""Deterministic .npz files: the same arrays give the same bytes (fixed zip entry dates).

Deflate at level 1, not zlib's default 6: on setpoint arrays it is about 1.6x faster and the
file only ~0.4 % larger (benchmarks/peers.py prints both for a one-hour program); the level is
fixed, so the bytes stay reproducible.
"""

from __future__ import annotations

import io
import zipfile

import numpy as np

COMPRESS_LEVEL = 1


def write_npz(handle, arrays: dict[str, np.ndarray], level: int = COMPRESS_LEVEL) -> None:
    """Like numpy.savez_compressed, but reproducible byte for byte and without pickles."""
    with zipfile.ZipFile(handle, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=level) as archive:
        for name, array in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.ascontiguousarray(array), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, buffer.getvalue(), compresslevel=level)
