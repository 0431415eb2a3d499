"""Reads and writes the safetensors format with the standard library and torch only.

Layout: u64 little-endian header size N, N bytes of JSON header, then the data buffer.
Header: {"name": {"dtype": "F32", "shape": [...], "data_offsets": [begin, end]}, ...,
"__metadata__": {str: str}}; offsets are relative to the data buffer.
"""
import json
import mmap
import struct
import warnings

import torch

_DTYPES = {torch.float32: ("F32", 4), torch.float16: ("F16", 2), torch.bfloat16: ("BF16", 2),
           torch.int64: ("I64", 8), torch.int32: ("I32", 4), torch.int16: ("I16", 2),
           torch.int8: ("I8", 1), torch.uint8: ("U8", 1), torch.float64: ("F64", 8)}
_BY_NAME = {name: (dt, size) for dt, (name, size) in _DTYPES.items()}


def save(tensors, path, metadata=None):
    """Writes a dict name -> tensor to `path`; tensors are written in sorted name order."""
    header = {}
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in metadata.items()}
    blobs = []
    offset = 0
    for name in sorted(tensors):
        t = tensors[name].detach().contiguous().cpu()
        dtype_name, _ = _DTYPES[t.dtype]
        if t.dtype == torch.bfloat16:
            raw = memoryview(t.view(torch.int16).numpy()).cast("B")
        else:
            raw = memoryview(t.numpy()).cast("B") if t.numel() else b""
        header[name] = {"dtype": dtype_name, "shape": list(t.shape),
                        "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    text = json.dumps(header, separators=(",", ":")).encode()
    # pad so that the data buffer starts 8-byte aligned
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for raw in blobs:
            f.write(raw)


def load(path):
    """Returns (dict name -> tensor, metadata dict); the tensors are the caller's to write."""
    tensors, metadata = load_mapped(path)
    return {name: t.clone() for name, t in tensors.items()}, metadata


def load_mapped(path):
    """Like load, but every tensor is a read-only view of the file mapped into memory: a caller
    that copies them (the training set's torch.cat over shards) holds the data once, not twice.
    The tensors must not be written: the mapping is read-only and a write faults. ValueError if
    the header does not fit the file."""
    with open(path, "rb") as f:
        mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    if len(mm) < 8:
        raise ValueError(f"{path}: {len(mm)} bytes, shorter than the 8-byte header size")
    (n,) = struct.unpack("<Q", mm[:8])
    if 8 + n > len(mm):
        raise ValueError(f"{path}: header of {n} bytes runs past the file's {len(mm)}")
    header = json.loads(mm[8:8 + n])
    base = 8 + n
    metadata = header.pop("__metadata__", {})
    out = {}
    with warnings.catch_warnings():
        # torch warns on every non-writable buffer; these views are only read
        warnings.filterwarnings("ignore", message="The given buffer is not writable")
        for name, info in header.items():
            dt, size = _BY_NAME[info["dtype"]]
            begin, end = info["data_offsets"]
            if not 0 <= begin <= end <= len(mm) - base or (end - begin) % size:
                raise ValueError(f"{path}: tensor {name!r} data_offsets {begin}..{end} do not fit "
                                 f"the {len(mm) - base}-byte buffer in {size}-byte elements")
            if end == begin:
                out[name] = torch.empty(info["shape"], dtype=dt)
                continue
            view_dt = torch.int16 if dt == torch.bfloat16 else dt
            t = torch.frombuffer(mm, dtype=view_dt, count=(end - begin) // size, offset=base + begin)
            out[name] = (t.view(torch.bfloat16) if dt == torch.bfloat16 else t).reshape(info["shape"])
    return out, metadata
