"""Surface Evolver unit-cell models of equal sintering grains (../../docs/surfaces.md).

Each builder returns a Mesh: a coarse triangulation of the cell at centre distance s (R = 1) with
the constraints of ../shared/docs/SURFACES-METHOD.md. Constraint formulas use the Evolver
parameter `ss` (= s), so the energy derivative only changes `ss` and re-minimises the same mesh.
"""
import math

# Facet colours mark the facet kind; Evolver copies colours to the facets a refinement makes.
FREE1, GB, FREE2 = 1, 2, 4
GB2 = 5  # bcc: a square ({100}) GB with a second neighbour
MIRROR = 3  # a facet of zero tension on a mirror plane: closes a body for its volume only


class Mesh:
    def __init__(self, lattice, branch, s, psi_deg):
        self.lattice, self.branch, self.s, self.psi = lattice, branch, s, psi_deg
        self.constraints = {}  # number -> (formula, content or None)
        self.verts = []  # (x, y, z, frozenset of constraints)
        self.faces = []  # (v0, v1, v2, colour, tension, outward reference point or None)
        self.bodies = {}  # body -> (target volume, [(face index, sign)])
        self.header = []  # datafile options before the parameters
        self.copies = 1  # cells of this kind in the lattice cell the energy refers to
        # Straight junction lines whose interior vertices no energy places (flat facets on both
        # sides): (fixed end, moving end, constraint, constraint), vertex indices.
        self.lines = []

    def vertex(self, p, cons=()):
        self.verts.append((p[0], p[1], p[2], frozenset(cons)))
        return len(self.verts) - 1

    def face(self, a, b, c, colour, tension, outward_from, body_signs, toward=False):
        """Triangle oriented so that its normal points away from `outward_from` (toward it if
        `toward`: a pore surface about its centre)."""
        pa, pb, pc = (self.verts[i][:3] for i in (a, b, c))
        n = cross(sub(pb, pa), sub(pc, pa))
        cen = [(pa[k] + pb[k] + pc[k]) / 3 for k in range(3)]
        if (dot(n, sub(cen, outward_from)) < 0) != toward:
            b, c = c, b
        self.faces.append((a, b, c, colour, tension))
        for body, sign in body_signs:
            self.bodies[body][1].append((len(self.faces) - 1, sign))

    def datafile(self):
        cos_psi = math.cos(math.radians(self.psi))
        out = [f"// {self.lattice} {self.branch} s = {self.s} psi = {self.psi}", *self.header,
               f"parameter ss = {self.s!r}", f"parameter cpsi = {cos_psi!r}", ""]
        for k, (formula, content) in sorted(self.constraints.items()):
            out.append(f"constraint {k}\nformula: {formula}")
            if content:
                out.append("content:\n" + "\n".join(f"c{i + 1}: {c}" for i, c in enumerate(content)))
            out.append("")
        out.append("vertices")
        for i, (x, y, z, cons) in enumerate(self.verts):
            c = (" constraints " + " ".join(map(str, sorted(cons)))) if cons else ""
            out.append(f"{i + 1} {x!r} {y!r} {z!r}{c}")
        edges, out_edges = {}, ["", "edges"]

        def edge(a, b):
            if (a, b) in edges:
                return edges[(a, b)]
            if (b, a) in edges:
                return -edges[(b, a)]
            edges[(a, b)] = len(edges) + 1
            cons = self.verts[a][3] & self.verts[b][3]
            c = (" constraints " + " ".join(map(str, sorted(cons)))) if cons else ""
            out_edges.append(f"{len(edges)} {a + 1} {b + 1}{c}")
            return edges[(a, b)]

        faces_out = ["", "faces"]
        for i, (a, b, c, colour, tension) in enumerate(self.faces):
            e = (edge(a, b), edge(b, c), edge(c, a))
            cons = self.verts[a][3] & self.verts[b][3] & self.verts[c][3]
            cs = (" constraints " + " ".join(map(str, sorted(cons)))) if cons else ""
            faces_out.append(f"{i + 1} {e[0]} {e[1]} {e[2]} tension {tension!r} color {colour}{cs}")
        out += out_edges + faces_out + ["", "bodies"]
        for body, (vol, members) in sorted(self.bodies.items()):
            out.append(f"{body} " + " ".join(str(s * (f + 1)) for f, s in members) + f" volume {vol!r}")
        return "\n".join(out) + "\n"


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def on_sphere(p, centre, r):
    d = sub(p, centre)
    n = math.sqrt(dot(d, d))
    return [centre[k] + r * d[k] / n for k in range(3)]


def patch(mesh, loop, centre, r, rings, colour, tension, body_signs, outward_from, toward=False):
    """Free-surface patch: a boundary loop of vertex ids filled by rings shrinking to one apex,
    the ring points pushed onto the sphere (centre, r) that starts the evolution. Facets face
    away from `outward_from` (toward it if `toward`)."""
    pts = [mesh.verts[i][:3] for i in loop]
    mean = [sum(p[k] for p in pts) / len(pts) for k in range(3)]
    apex = on_sphere(mean, centre, r)
    prev = loop
    for j in range(1, rings):
        lam = j / rings
        ring = [mesh.vertex(on_sphere([(1 - lam) * p[k] + lam * apex[k] for k in range(3)], centre, r))
                for p in pts]
        n = len(ring)
        for i in range(n):
            a, b, c, d = prev[i], prev[(i + 1) % n], ring[(i + 1) % n], ring[i]
            mesh.face(a, b, c, colour, tension, outward_from, body_signs, toward)
            mesh.face(a, c, d, colour, tension, outward_from, body_signs, toward)
        prev = ring
    top = mesh.vertex(apex)
    for i in range(len(prev)):
        mesh.face(prev[i], prev[(i + 1) % len(prev)], top, colour, tension, outward_from, body_signs,
                  toward)


def arc(mesh, p0, p1, centre, r, n, cons):
    """n - 1 interior vertices on the circle arc from p0 to p1 (both on the sphere (centre, r))."""
    ids = []
    for j in range(1, n):
        t = j / n
        ids.append(mesh.vertex(on_sphere([(1 - t) * p0[k] + t * p1[k] for k in range(3)], centre, r),
                               cons))
    return ids


def start_sphere(d):
    """Contact radius and radius of the starting sphere cut at distance d from its centre: the
    unit sphere's cut, but never a contact below 0.35 (near s = 2 the unit sphere barely reaches
    the wall and a coarse mesh of a tiny contact tangles; the volume constraint fixes the size)."""
    a = max(math.sqrt(max(1 - d * d, 0.0)), 0.35)
    return a, math.sqrt(d * d + a * a)


def sc_cell(mesh):
    # 1-3: mirror planes x, y, z = 0; 4-6: grain-boundary walls x, y, z = s/2.
    for k, c in enumerate("xyz"):
        mesh.constraints[k + 1] = (f"{c} = 0", None)
        mesh.constraints[k + 4] = (f"{c} = ss/2", None)
    mesh.bodies[1] = (math.pi / 6, [])


def build_sc_open(s, psi_deg, n=3, rings=3):
    """1/8 grain, three GB quarter discs on the walls, the free surface meeting all six planes."""
    m = Mesh("sc", "open_pores", s, psi_deg)
    sc_cell(m)
    h = s / 2
    a, r0 = start_sphere(h)
    o = [0.0, 0.0, 0.0]
    cos_psi = math.cos(math.radians(psi_deg))
    loop = []
    # Walk the six boundary arcs: wall x, mirror z, wall y, mirror x, wall z, mirror y.
    corners = []
    for w in range(3):  # wall axis w: contact arc from the plane of axis (w+2) to that of (w+1)
        u, v = (w + 1) % 3, (w + 2) % 3
        p_start = [0.0] * 3; p_start[w] = h; p_start[v] = a   # on wall w and mirror u
        p_end = [0.0] * 3; p_end[w] = h; p_end[u] = a         # on wall w and mirror v
        corners.append((w, u, v, p_start, p_end))
    for idx, (w, u, v, p_start, p_end) in enumerate(corners):
        i0 = m.vertex(p_start, {w + 4, u + 1})
        wall_centre = [0.0] * 3; wall_centre[w] = h
        mid = arc(m, p_start, p_end, wall_centre, a, n, {w + 4})
        i1 = m.vertex(p_end, {w + 4, v + 1})
        # GB quarter disc: fan from the wall centre (on the wall and both mirrors).
        c = m.vertex(wall_centre, {w + 4, u + 1, v + 1})
        chain = [i0] + mid + [i1]
        for j in range(len(chain) - 1):
            m.face(c, chain[j], chain[j + 1], GB, cos_psi, o, [(1, 1)])
        loop += chain
        # Mirror arc on plane v from p_end to the next wall's start (next wall is u).
        nxt = corners[(idx + 1) % 3][3]
        loop += arc(m, p_end, nxt, o, r0, n, {v + 1})
    patch(m, loop, o, r0, rings, FREE1, 1.0, [(1, 1)], o)
    return m


def build_sc_closed(s, psi_deg, n=3, rings=3):
    """1/8 grain filling the cube but for a pore at the corner (s/2, s/2, s/2); the GB facets meet
    along the cube edges (junction lines)."""
    m = Mesh("sc", "closed_pores", s, psi_deg)
    sc_cell(m)
    h = s / 2
    o = [0.0, 0.0, 0.0]
    corner = [h, h, h]
    rho = 0.5 * h  # starting pore radius around the corner
    cos_psi = math.cos(math.radians(psi_deg))
    # Pore points on the three cube edges through the corner: edge along axis k.
    edge_pt = {}
    for k in range(3):
        p = [h, h, h]; p[k] = h - rho
        cons = {j + 4 for j in range(3) if j != k}
        edge_pt[k] = (p, m.vertex(p, cons))
    loop = []
    wall_chain = {}
    for w in range(3):  # contact arc on wall w from the edge along axis u to the edge along v
        u, v = (w + 1) % 3, (w + 2) % 3
        (pu, iu), (pv, iv) = edge_pt[u], edge_pt[v]
        mid = arc(m, pu, pv, corner, rho, n, {w + 4})
        wall_chain[w] = [iu] + mid + [iv]
        loop += [iu] + mid
    patch(m, loop, corner, rho, rings, FREE1, 1.0, [(1, 1)], o)
    for w in range(3):
        u, v = (w + 1) % 3, (w + 2) % 3
        # Wall w face: corners on the mirrors; fan from the corner on both mirrors u, v.
        base = [0.0] * 3; base[w] = h
        ib = m.vertex(base, {w + 4, u + 1, v + 1})
        pu_end = [0.0] * 3; pu_end[w] = h; pu_end[u] = h  # on wall w, wall u, mirror v
        pv_end = [0.0] * 3; pv_end[w] = h; pv_end[v] = h
        iu_end = shared_vertex(m, pu_end, {w + 4, u + 4, v + 1})
        iv_end = shared_vertex(m, pv_end, {w + 4, v + 4, u + 1})
        # wall_chain[w] starts on the edge along axis u (walls w, v): next to the corner on
        # walls w, v; it ends next to the corner on walls w, u.
        chain = [iv_end] + wall_chain[w] + [iu_end]
        for j in range(len(chain) - 1):
            m.face(ib, chain[j], chain[j + 1], GB, cos_psi, o, [(1, 1)])
    return m


def shared_vertex(mesh, p, cons):
    for i, (x, y, z, c) in enumerate(mesh.verts):
        if abs(x - p[0]) + abs(y - p[1]) + abs(z - p[2]) < 1e-12:
            return i
    return mesh.vertex(p, cons)


def bcc_wedge_cell(m, x_h_content):
    """The wedge's planes (1: z = 0, 2: x = y, 3: y = z, 4: x = h, 5: the (111) GB plane) and its
    two bodies of 1/48 grain each; volumes by symmetric_content, with the edge integral on x = h
    for body 2's mirror region there when `x_h_content` (else facets close that region)."""
    m.copies = 6  # wedges per cube (one whole GB)
    m.header = ["symmetric_content"]
    m.constraints[1] = ("z = 0", None)
    m.constraints[2] = ("x - y = 0", None)
    m.constraints[3] = ("y - z = 0", None)
    m.constraints[4] = ("x = ss/sqrt(3)", ("0", "(ss/sqrt(3))/6*(z - ss/sqrt(3))",
                                           "-(ss/sqrt(3))/6*(y - ss/sqrt(3))") if x_h_content else None)
    m.constraints[5] = ("x + y + z = ss*sqrt(3)/2", None)
    m.bodies[1] = (math.pi / 36, [])
    m.bodies[2] = (math.pi / 36, [])


def build_bcc(s, psi_deg, n=3, rings=3):
    """1/48 of the two-grain cube: the wedge 0 <= z <= y <= x <= h (h = s/sqrt(3)), bounded by four
    mirror planes of bcc (z = 0, x = y, y = z, x = h). It holds 1/48 of the grain at the origin
    (body 1) and 1/48 of its (111) neighbour at (h, h, h) (body 2), and a 60-degree sector of the
    shared flat GB on x + y + z = 3h/2. The (111) bond axis is the edge x = y = z, so the contact
    cannot slide off it (in the whole cube that mode is a saddle direction: docs/surfaces.md)."""
    m = Mesh("bcc", "open_pores", s, psi_deg)
    h = s / math.sqrt(3)
    # symmetric_content: body volume = (1/3) of the flux of the position through its facets. The
    # planes z = 0, x = y, y = z pass through the origin and add nothing; body 2's region on
    # x = h adds (h/3) * its area, supplied by the edge integral on x = h (the field is radial
    # about the corner (h, h, h), so the two plane edges through that corner, which are no mesh
    # edges, add nothing either).
    bcc_wedge_cell(m, x_h_content=True)
    a, r0 = start_sphere(s / 2)
    o, c2 = [0.0, 0.0, 0.0], [h, h, h]
    c_mid = [h / 2] * 3
    ea = [2 / math.sqrt(6), -1 / math.sqrt(6), -1 / math.sqrt(6)]  # in the GB, on y = z
    eb = [1 / math.sqrt(6), 1 / math.sqrt(6), -2 / math.sqrt(6)]   # in the GB, on x = y
    e2 = [(eb[k] - 0.5 * ea[k]) / (math.sqrt(3) / 2) for k in range(3)]
    pa = [c_mid[k] + a * ea[k] for k in range(3)]
    pb = [c_mid[k] + a * eb[k] for k in range(3)]
    ia, ib = m.vertex(pa, {3, 5}), m.vertex(pb, {2, 5})
    contact = [ia]
    for j in range(1, 2 * n):  # the 60-degree contact arc, from the y = z plane to x = y
        phi = math.pi / 3 * j / (2 * n)
        contact.append(m.vertex([c_mid[k] + a * (math.cos(phi) * ea[k] + math.sin(phi) * e2[k])
                                 for k in range(3)], {5}))
    contact.append(ib)
    ic = m.vertex(c_mid, {2, 3, 5})
    for j in range(len(contact) - 1):
        m.face(ic, contact[j], contact[j + 1], GB, 2 * math.cos(math.radians(psi_deg)), o,
               [(1, 1), (2, -1)])
    # Body 1: contact arc (A -> B), down x = y to z = 0, along z = 0 to the x axis, up y = z to A.
    q1 = [r0 / math.sqrt(2), r0 / math.sqrt(2), 0.0]
    q2 = [r0, 0.0, 0.0]
    i1, i2 = m.vertex(q1, {1, 2}), m.vertex(q2, {1, 3})
    loop1 = (contact + arc(m, pb, q1, o, r0, n, {2}) + [i1] + arc(m, q1, q2, o, r0, n, {1}) + [i2]
             + arc(m, q2, pa, o, r0, n, {3}))
    patch(m, loop1, o, r0, rings, FREE1, 1.0, [(1, 1)], o)
    # Body 2: contact arc (A -> B), along x = y to x = h, along x = h to y = z, back along y = z.
    q3 = [h, h, h - r0]
    q4 = [h, h - r0 / math.sqrt(2), h - r0 / math.sqrt(2)]
    i3, i4 = m.vertex(q3, {2, 4}), m.vertex(q4, {3, 4})
    loop2 = (contact + arc(m, pb, q3, c2, r0, n, {2}) + [i3] + arc(m, q3, q4, c2, r0, n, {4}) + [i4]
             + arc(m, q4, pa, c2, r0, n, {3}))
    patch(m, loop2, c2, r0, rings, FREE2, 1.0, [(2, 1)], c2)
    return m


def segment(mesh, p0, p1, n, cons):
    """n - 1 interior vertices on the straight segment from p0 to p1."""
    return [mesh.vertex([p0[k] + j / n * (p1[k] - p0[k]) for k in range(3)], cons) for j in range(1, n)]


def build_bcc_closed(s, psi_deg, n=3, rings=3, rho=0.25):
    """The bcc wedge when every face of the grain's cell is a GB: the (111) GB fills its hexagon
    sector and meets grain 1's square GB (x = h) and grain 2's (z = 0) along junction lines on the
    hexagon edges (x = h, y + z = h/2 and z = 0, x + y = 3h/2); the pore is isolated at the cell
    vertex W = (h, h/2, 0), where four grains meet (the final-stage pore of a truncated
    octahedron). Body 1's pore surface meets its square GB at psi and the mirror z = 0; body 2's
    its square GB and the mirror x = h. The start: a pore sphere of radius rho * h about W.
    Body 2's mirror region on x = h is closed by facets of zero tension, so every body's volume
    is its facets' flux and no constraint needs a content integral (an edge integral on x = h
    would also act on grain 1's square GB edges there)."""
    m = Mesh("bcc", "closed_pores", s, psi_deg)
    h = s / math.sqrt(3)
    bcc_wedge_cell(m, x_h_content=False)
    o, c2 = [0.0, 0.0, 0.0], [h, h, h]
    cos_psi = math.cos(math.radians(psi_deg))
    r = rho * h
    W = [h, h / 2, 0.0]
    c_mid, Q, R = [h / 2] * 3, [h, h / 4, h / 4], [3 * h / 4, 3 * h / 4, 0.0]
    O1, O2 = [h, 0.0, 0.0], [h, h, 0.0]
    pA1, pB2 = [h, h / 2 - r, 0.0], [h, h / 2 + r, 0.0]
    pJ1 = [h, h / 2 - r / math.sqrt(2), r / math.sqrt(2)]
    pJ2 = [h - r / math.sqrt(2), h / 2 + r / math.sqrt(2), 0.0]
    iC, iQ, iR = m.vertex(c_mid, {2, 3, 5}), m.vertex(Q, {3, 4, 5}), m.vertex(R, {1, 2, 5})
    iO1, iO2 = m.vertex(O1, {1, 3, 4}), m.vertex(O2, {1, 2, 4})
    iA1, iB2 = m.vertex(pA1, {1, 4}), m.vertex(pB2, {1, 4})
    iJ1, iJ2 = m.vertex(pJ1, {4, 5}), m.vertex(pJ2, {1, 5})
    # The pore's curves, arcs about W: grain 1's square rim (x = h), the (111) contact line,
    # grain 2's square rim (z = 0), and the two mirror traces.
    rim1 = [iA1] + arc(m, pA1, pJ1, W, r, n, {4}) + [iJ1]
    line = [iJ1] + arc(m, pJ1, pJ2, W, r, n, {5}) + [iJ2]
    rim2 = [iB2] + arc(m, pB2, pJ2, W, r, n, {1}) + [iJ2]
    trace1 = arc(m, pJ2, pA1, W, r, n, {1})          # body 1 on z = 0, J2 -> A1
    trace2 = arc(m, pJ1, pB2, W, r, n, {4})          # body 2 on x = h, J1 -> B2
    # The junction lines (straight, on the hexagon edges).
    junc1 = [iQ] + segment(m, Q, pJ1, n, {4, 5}) + [iJ1]       # (111) | square 1, on x = h
    junc2 = [iJ2] + segment(m, pJ2, R, n, {1, 5}) + [iR]       # (111) | square 2, on z = 0
    m.lines = [(iQ, iJ1, 4, 5), (iR, iJ2, 1, 5)]

    def fan(centre, chain, colour, tension, outward, bodies):
        # The polygon's two sides through the centre (on the wedge's mirror planes) are the
        # first and last fan edges, with no vertices of their own.
        for j in range(len(chain) - 1):
            m.face(centre, chain[j], chain[j + 1], colour, tension, outward, bodies)

    # (111) GB: C -> Q -> J1 -> (contact line) -> J2 -> R -> C, fanned from C.
    fan(iC, junc1 + line[1:] + junc2[1:], GB, 2 * cos_psi, o, [(1, 1), (2, -1)])
    # Grain 1's square GB on x = h: O1 -> A1 -> (rim) -> J1 -> Q -> O1, fanned from O1.
    fan(iO1, rim1 + junc1[::-1][1:], GB2, cos_psi, o, [(1, 1)])
    # Grain 2's square GB on z = 0: O2 -> B2 -> (rim) -> J2 -> R -> O2, fanned from O2.
    fan(iO2, rim2 + junc2[1:], GB2, cos_psi, c2, [(2, 1)])
    # Body 2's mirror region on x = h: c2 -> Q -> J1 -> (trace) -> B2 -> O2 -> c2, tension 0.
    ic2 = m.vertex(c2, {2, 3, 4})
    fan(ic2, junc1 + trace2 + [iB2, iO2], MIRROR, 0.0, c_mid, [(2, 1)])
    # Pore surfaces (their outward normal, out of the grain, points into the pore).
    patch(m, rim1 + line[1:] + trace1, W, r, rings, FREE1, 1.0, [(1, 1)], W, toward=True)
    patch(m, rim2 + line[::-1][1:] + trace2, W, r, rings, FREE2, 1.0, [(2, 1)], W, toward=True)
    return m


BUILDERS = {("sc", "open_pores"): build_sc_open, ("sc", "closed_pores"): build_sc_closed,
            ("bcc", "open_pores"): build_bcc, ("bcc", "closed_pores"): build_bcc_closed}
