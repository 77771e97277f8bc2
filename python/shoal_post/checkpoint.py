"""shoal's checkpoint.bin, read (src/io/checkpoint.cpp writes it): the magic "SHOALCK1", a
little-endian uint64 entry count, then per entry a type byte ('d' float64, 'i' int64), a uint32
name length, the name, a uint64 element count and the elements.

The layout is shoal's own and may change with it; the particle frames and packing files are the
stable way out. This reader exists for what only the checkpoint holds (e.g. the contact springs
of a packing file written before packing.h5 kept them)."""
import struct

import numpy as np

MAGIC = b"SHOALCK1"


def read_checkpoint(path):
    """name -> numpy array (float64 or int64) of every entry of a checkpoint file."""
    out = {}
    with open(path, "rb") as f:
        if f.read(8) != MAGIC:
            raise ValueError("%s is not a shoal checkpoint" % path)
        (entries,) = struct.unpack("<Q", f.read(8))
        for _ in range(entries):
            kind = f.read(1)
            (length,) = struct.unpack("<I", f.read(4))
            name = f.read(length).decode()
            (count,) = struct.unpack("<Q", f.read(8))
            if kind not in (b"d", b"i"):
                raise ValueError("%s: entry %r has unknown type %r" % (path, name, kind))
            dtype = np.float64 if kind == b"d" else np.int64
            data = f.read(8 * count)
            if len(data) != 8 * count:
                raise ValueError("%s: entry %r is cut short" % (path, name))
            out[name] = np.frombuffer(data, dtype=dtype)
    return out


def springs_from_checkpoint(path):
    """The grain-grain contacts of a checkpoint's neighbour list (touching entries, neighbour
    code < 0), each pair once by id (the smaller first) with the spring of the smaller-id grain,
    as DemSystem::contact_springs writes them into packing.h5: (ids (m, 2), spring (m, 3))."""
    c = read_checkpoint(path)
    ids, offsets, codes = c["dem.id"], c["dem.list.offsets"], c["dem.list.neighbors"]
    hist = c["dem.list.history"].reshape(-1, 3)
    rows = np.repeat(np.arange(len(ids)), np.diff(offsets))
    touching = codes < 0
    a, b = ids[rows[touching]], ids[~codes[touching]]
    s = hist[touching] * np.where(a < b, 1.0, -1.0)[:, None]
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    _, first = np.unique(pairs, axis=0, return_index=True)  # a full list holds each pair twice
    first.sort()
    return pairs[first], s[first]
