#!/usr/bin/python3
"""Fabric of a contacts VTP frame (grainlab's vtk/contacts_*.vtp): the second-order fabric tensor of the contact
normals, F = <n n> over every line of the frame (a line joins the two centres of a ball-ball contact), and its
anisotropy about z, a_z = F_zz - (F_xx + F_yy)/2 (0: isotropic; > 0: more vertical contacts).

usage: contact_fabric.py FRAME.vtp [FRAME.vtp ...]     (one line per frame: contacts, F_xx F_yy F_zz, a_z)
Reads the appended raw, zlib-compressed arrays that grainlab writes (header UInt64); no numpy needed.
"""
import math
import re
import struct
import sys
import zlib


def arrays(path):
    with open(path, "rb") as f:
        raw = f.read()
    head, _, rest = raw.partition(b"<AppendedData encoding=\"raw\">")
    data = rest[rest.index(b"_") + 1:]
    out = {}
    for m in re.finditer(rb'<DataArray type="(\w+)" Name="(\w+)"(?: NumberOfComponents="(\d+)")? format="appended" '
                         rb'offset="(\d+)"', head):
        typ, name, ncomp, off = m.group(1).decode(), m.group(2).decode(), int(m.group(3) or 1), int(m.group(4))
        nblocks = struct.unpack_from("<Q", data, off)[0]
        sizes = struct.unpack_from(f"<{3 + nblocks}Q", data, off)[3:]
        pos, buf = off + 8 * (3 + nblocks), b""
        for s in sizes:
            buf += zlib.decompress(data[pos:pos + s])
            pos += s
        fmt = {"Float64": "d", "Int64": "q", "UInt32": "I"}[typ]
        vals = struct.unpack(f"<{len(buf) // struct.calcsize(fmt)}{fmt}", buf)
        out[name] = [vals[k:k + ncomp] for k in range(0, len(vals), ncomp)] if ncomp > 1 else list(vals)
    return out


def fabric(path):
    a = arrays(path)
    p, conn = a["position"], a["connectivity"]
    F = [[0.0] * 3 for _ in range(3)]
    n_c = 0
    for k in range(0, len(conn), 2):
        d = [p[conn[k + 1]][i] - p[conn[k]][i] for i in range(3)]
        L = math.sqrt(sum(x * x for x in d))
        if L == 0.0:
            continue
        n = [x / L for x in d]
        for i in range(3):
            for j in range(3):
                F[i][j] += n[i] * n[j]
        n_c += 1
    F = [[x / n_c for x in row] for row in F]
    return n_c, F


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    for path in sys.argv[1:]:
        n_c, F = fabric(path)
        print(f"{path}\tcontacts {n_c}\tF_xx {F[0][0]:.4f} F_yy {F[1][1]:.4f} F_zz {F[2][2]:.4f}\t"
              f"a_z {F[2][2] - 0.5 * (F[0][0] + F[1][1]):+.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
