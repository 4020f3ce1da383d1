"""Zarr v3 codecs of the sequence store (docs/sequence_format.md). Registered with zarr when this
module is imported (:mod:`sixdof.sequences` does, before it opens or writes a store) and through
the ``zarr.codecs`` entry point of the installed package, so ``zarr.open`` reads a sequence store
wherever ``sixdof`` is installed.

``sixdof.axis_delta`` (:class:`AxisDelta`): PNG's "Sub" prediction as an array-to-array codec. For
an unsigned integer chunk :math:`x` with :math:`b` bits and the codec's ``axis``,

.. math:: r_0 = x_0, \\qquad r_k = (x_k - x_{k-1}) \\bmod 2^b \\quad (k \\ge 1)

along that axis (the other axes untouched), and the decoder's running sum

.. math:: x_k = \\Big(\\sum_{j \\le k} r_j\\Big) \\bmod 2^b

inverts it exactly. On the colour arrays the axis is the image width of one channel: neighbouring
pixels of a channel differ by the sensor noise and edges, so the residuals are small numbers that
zstd codes in fewer bits than the raw intensities (measured in
:func:`sixdof.sequences._image_codecs`)."""
from __future__ import annotations

import asyncio
from dataclasses import dataclass

import numpy as np
from zarr.abc.codec import ArrayArrayCodec
from zarr.core.common import parse_named_configuration
from zarr.registry import register_codec

AXIS_DELTA = "sixdof.axis_delta"


def _check(x: np.ndarray, axis: int) -> None:
    if x.dtype.kind != "u":
        raise TypeError(f"{AXIS_DELTA}: unsigned integers only, got {x.dtype}")
    if not 0 <= axis < x.ndim:
        raise ValueError(f"{AXIS_DELTA}: axis {axis} of a chunk with {x.ndim} dimensions")


def delta_encode(x: np.ndarray, axis: int) -> np.ndarray:
    """Residuals ``r`` of ``x`` along ``axis`` (module docstring), same dtype and shape."""
    x = np.asarray(x)
    _check(x, axis)
    r = x.copy()
    hi = [slice(None)] * x.ndim
    lo = [slice(None)] * x.ndim
    hi[axis], lo[axis] = slice(1, None), slice(None, -1)
    np.subtract(x[tuple(hi)], x[tuple(lo)], out=r[tuple(hi)])  # unsigned: wraps modulo 2**bits
    return r


def delta_decode(r: np.ndarray, axis: int) -> np.ndarray:
    """``x`` from its residuals along ``axis``: the running sum modulo 2**bits."""
    r = np.asarray(r)
    _check(r, axis)
    return np.cumsum(r, axis=axis, dtype=r.dtype)


@dataclass(frozen=True)
class AxisDelta(ArrayArrayCodec):
    """``sixdof.axis_delta`` with configuration ``{"axis": k}`` (module docstring); ``k`` indexes
    the chunk's axes, which are the array's."""

    is_fixed_size = True
    axis: int

    def __init__(self, *, axis: int) -> None:
        if isinstance(axis, bool) or not isinstance(axis, int) or axis < 0:
            raise ValueError(f"{AXIS_DELTA}: axis must be a non-negative integer, got {axis!r}")
        object.__setattr__(self, "axis", axis)

    @classmethod
    def from_dict(cls, data):
        _, configuration = parse_named_configuration(data, AXIS_DELTA)
        if set(configuration) != {"axis"}:
            raise ValueError(f"{AXIS_DELTA}: configuration must be {{'axis': <int>}}, got {configuration!r}")
        return cls(**configuration)

    def to_dict(self):
        return {"name": AXIS_DELTA, "configuration": {"axis": self.axis}}

    def validate(self, shape, dtype, chunk_grid) -> None:
        if self.axis >= len(shape):
            raise ValueError(f"{AXIS_DELTA}: axis {self.axis} of an array with {len(shape)} dimensions")
        if np.dtype(dtype.to_native_dtype()).kind != "u":
            raise ValueError(f"{AXIS_DELTA}: unsigned integer arrays only, got {dtype}")

    def resolve_metadata(self, chunk_spec):
        return chunk_spec

    def _decode_sync(self, chunk_array, chunk_spec):
        x = delta_decode(chunk_array.as_ndarray_like(), self.axis)
        return chunk_spec.prototype.nd_buffer.from_ndarray_like(x)

    def _encode_sync(self, chunk_array, chunk_spec):
        r = delta_encode(chunk_array.as_ndarray_like(), self.axis)
        return chunk_spec.prototype.nd_buffer.from_ndarray_like(r)

    # in a worker thread, as zarr runs its own compressors: numpy's running sum releases the GIL, so
    # a shard's chunks decode in parallel (a shard of dog's colour frames: 0.92-0.98 ms a frame,
    # against 1.04 in the event loop and 0.88-0.91 for format version 1's Blosc)
    async def _decode_single(self, chunk_array, chunk_spec):
        return await asyncio.to_thread(self._decode_sync, chunk_array, chunk_spec)

    async def _encode_single(self, chunk_array, chunk_spec):
        return await asyncio.to_thread(self._encode_sync, chunk_array, chunk_spec)

    def compute_encoded_size(self, input_byte_length: int, _chunk_spec) -> int:
        return input_byte_length


register_codec(AXIS_DELTA, AxisDelta)
