"""Deterministic .npz files: the same arrays give the same bytes (fixed zip entry dates)."""

from __future__ import annotations

import io
import zipfile

import numpy as np


def write_npz(handle, arrays: dict[str, np.ndarray]) -> None:
    """Like numpy.savez_compressed, but reproducible byte for byte and without pickles."""
    with zipfile.ZipFile(handle, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.ascontiguousarray(array), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, buffer.getvalue())
