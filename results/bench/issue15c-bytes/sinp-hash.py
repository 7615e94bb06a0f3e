#!/usr/bin/env python3
# SHA-256 of a .sinp packing without its time_s.* metadata (the only run-dependent bytes),
# plus the SHA-256 of the whole file. Usage: sinp-hash.py FILE...
import hashlib, struct, sys
for path in sys.argv[1:]:
    b = open(path, 'rb').read()
    assert b[:8] == b'SINTERPK'
    pos = 8 + 4 + 4
    n, = struct.unpack_from('<Q', b, pos); pos += 8
    pos += 8 + 24 * n + 8 * n
    ns, = struct.unpack_from('<Q', b, pos); pos += 8
    for _ in range(ns):
        l, = struct.unpack_from('<I', b, pos); pos += 4 + l
    body = b[:pos]
    nm, = struct.unpack_from('<Q', b, pos); pos += 8
    meta = []
    for _ in range(nm):
        l, = struct.unpack_from('<I', b, pos); k = b[pos+4:pos+4+l]; pos += 4 + l
        l, = struct.unpack_from('<I', b, pos); v = b[pos+4:pos+4+l]; pos += 4 + l
        if not k.startswith(b'time_s.'): meta.append(k + b'=' + v)
    assert pos + 32 == len(b)
    h = hashlib.sha256(body + b'\n'.join(meta)).hexdigest()
    print(h, path)
