"""Vertex stage, clipping and triangle set-up as one warp kernel, with llvmpipe's arithmetic.

Measured against llvmpipe (Mesa 22.3) through moderngl and read from Mesa's sources;
tests/backends/test_agreement.py checks coverage, winners and depth against the GL backend:

* Vertex stage of mfpipe.conventions, float32, unfused as llvmpipe computes it:
  ``v = V p``; ``v.xy += lens_offset (v.z + lens_focus)``; ``c = P v``;
  ``c.xy += clip_offset c.w``; a plain camera (the
  light's) is ``c = P p`` alone, which gives the same bits as V = I and no offsets.
* Clipping (clipping.py) as the draw module does it: against -w <= x, y <= w and 0 <= z <= w
  (reversed-Z with GL_ZERO_TO_ONE: z = 0 is the far plane, z = w the near one) in the order
  +x, -x, +y, -y, z >= 0, z <= w (Sutherland-Hodgman, each new vertex, clip position and world
  position alike, interpolated from the end nearer to the plane); the polygon goes on as the fan
  (v[i-1], v[i], v[0]). llvmpipe has no guard band: triangles crossing the viewport's sides
  are clipped too.
* Viewport: ``x_w = fma(x (1 / w), W/2, W/2)``, the same for y and ``z_w = fma(z (1 / w), 1,
  0)`` (depth range scale 1, offset 0), fused as llvmpipe's vertex stage computes them; vertices
  made by clipping unfused, as the draw module's C code computes them.
* Snapping: window coordinates minus the pixel centre 0.5, times 256, rounded to the nearest
  even integer (8 bits of sub-pixel precision; the edge functions are then exact integers).
* Culling: the snapped area must be positive (counter-clockwise with y up); zero-area pieces
  draw nothing.
* Planes: depth, 1/w and world position / w are llvmpipe's planes (a0, d/dx, d/dy) through the
  unsnapped vertices, a counter-clockwise triangle set up in the order (v1, v0, v2), origin at
  the pixel whose centre is (0.5, 0.5); a pixel evaluates them as fma(d/dy, y, fma(d/dx, x, a0)).
"""

from __future__ import annotations

import warp as wp

from mfpipe_warp.clipping import (
    Polygon,
    Vertex,
    clip_polygon,
    clip_position,
    finite,
    outcode,
    world_position,
)

wp.set_module_options({"enable_backward": False})

SUBPIXEL = wp.constant(256)
"""Sub-pixel steps per pixel of the snapped window coordinates (llvmpipe: 8 bits)."""
SUB_BITS = wp.constant(3)
"""Low bits of a triangle's identity that number the pieces clipping cut it into (up to 7)."""
MAX_FACES = 1 << 29
"""Faces a visibility key can name (32 bits less SUB_BITS)."""
Windows = wp.types.matrix(shape=(10, 4), dtype=wp.float32)
"""Window x, y, z and 1/w of each polygon vertex."""
Planes = wp.types.matrix(shape=(4, 3), dtype=wp.float32)
"""Rows: the planes (a0, d/dx, d/dy) of 1/w and of world x/w, y/w, z/w (for the resolve)."""


@wp.struct
class Camera:
    """The vertex stage's uniforms."""

    view: wp.mat44
    proj: wp.mat44
    lens_offset: wp.vec2
    lens_focus: float
    clip_offset: wp.vec2
    plain: int
    """1: clip = proj p (no view matrix, no offsets)."""


@wp.struct
class ScreenTriangle:
    """One piece of a triangle after clipping, in snapped window coordinates, set up to draw."""

    x: wp.vec3i
    y: wp.vec3i
    box: wp.vec4i
    """Pixel bounds (xmin, xmax, ymin, ymax), inclusive, inside the target."""
    depth: wp.vec3
    """Plane (a0, d/dx, d/dy) of the window depth."""
    ident: wp.uint32
    """face << SUB_BITS | piece: the low half of the visibility key."""


@wp.func_native("return fmaf(a, b, c);")
def fma(a: wp.float32, b: wp.float32, c: wp.float32) -> wp.float32: ...


@wp.func_native("""
    uint32_t bits;
    memcpy(&bits, &x, sizeof(bits));
    return bits;
""")
def float_bits(x: wp.float32) -> wp.uint32: ...


@wp.func_native("""
    float value;
    memcpy(&value, &bits, sizeof(value));
    return value;
""")
def bits_float(bits: wp.uint32) -> wp.float32: ...


@wp.func
def vertex(p: wp.vec3, camera: Camera) -> wp.vec4:
    """Clip coordinates of a corner (conventions: lens offset in view space, then jitter)."""
    if camera.plain != 0:
        return camera.proj * wp.vec4(p[0], p[1], p[2], 1.0)
    v = camera.view * wp.vec4(p[0], p[1], p[2], 1.0)
    lens = v[2] + camera.lens_focus
    k = camera.lens_offset
    v = wp.vec4(v[0] + k[0] * lens, v[1] + k[1] * lens, v[2], v[3])
    c = camera.proj * v
    o = camera.clip_offset
    return wp.vec4(c[0] + o[0] * c[3], c[1] + o[1] * c[3], c[2], c[3])


@wp.func
def window(c: wp.vec4, half_size: wp.vec2) -> wp.vec4:
    """Window x, y, z and 1/w of an original vertex (fused, as llvmpipe's vertex stage)."""
    oow = 1.0 / c[3]
    return wp.vec4(
        fma(c[0] * oow, half_size[0], half_size[0]),
        fma(c[1] * oow, half_size[1], half_size[1]),
        fma(c[2] * oow, 1.0, 0.0),
        oow,
    )


@wp.func
def window_clipped(c: wp.vec4, half_size: wp.vec2) -> wp.vec4:
    """The same for a vertex made by clipping (unfused, as the draw module's C code)."""
    oow = 1.0 / c[3]
    return wp.vec4(
        c[0] * oow * half_size[0] + half_size[0],
        c[1] * oow * half_size[1] + half_size[1],
        c[2] * oow * 1.0 + 0.0,
        oow,
    )


@wp.func
def snap(v: float) -> int:
    """Window coordinate -> fixed point relative to the pixel centre (round half to even)."""
    return int(wp.rint((v - 0.5) * float(SUBPIXEL)))


@wp.func
def finite4(v: wp.vec4) -> bool:
    """Whether every component of v is finite (see clipping.finite)."""
    return finite(v[0]) and finite(v[1]) and finite(v[2]) and finite(v[3])


@wp.func
def snapped(a: wp.vec4, b: wp.vec4, c: wp.vec4) -> tuple[wp.vec3i, wp.vec3i, bool]:
    """Fixed-point window x and y of three vertices, and whether all are finite (if not, x
    and y are zero)."""
    if not (finite4(a) and finite4(b) and finite4(c)):
        return wp.vec3i(0), wp.vec3i(0), False
    return (wp.vec3i(snap(a[0]), snap(b[0]), snap(c[0])),
            wp.vec3i(snap(a[1]), snap(b[1]), snap(c[1])), True)


@wp.func
def bounds(x: wp.vec3i, y: wp.vec3i, finite: bool, target: wp.vec4i) -> wp.vec4i:
    """Pixel bounds (xmin, xmax, ymin, ymax) inside target (the same, inclusive: the pixels
    drawn) of a snapped window triangle; empty (xmin > xmax) if it is not finite, faces
    back, has no area or covers no pixel."""
    empty = wp.vec4i(1, 0, 1, 0)
    if not finite:
        return empty
    area = wp.int64(x[1] - x[0]) * wp.int64(y[2] - y[0]) - wp.int64(x[2] - x[0]) * wp.int64(
        y[1] - y[0]
    )
    if area <= wp.int64(0):
        return empty
    xmin = wp.max(-((-wp.min(wp.min(x[0], x[1]), x[2])) // SUBPIXEL), target[0])
    xmax = wp.min(wp.max(wp.max(x[0], x[1]), x[2]) // SUBPIXEL, target[1])
    ymin = wp.max(-((-wp.min(wp.min(y[0], y[1]), y[2])) // SUBPIXEL), target[2])
    ymax = wp.min(wp.max(wp.max(y[0], y[1]), y[2]) // SUBPIXEL, target[3])
    if xmin > xmax or ymin > ymax:
        return empty
    return wp.vec4i(xmin, xmax, ymin, ymax)  # type: ignore[call-overload]  # ints in a kernel


@wp.func
def plane(v0: float, v1: float, v2: float, g: wp.vec4, x0: float, y0: float) -> wp.vec3:
    """llvmpipe's calc_coef4: (a0, d/dx, d/dy) of a value at vertices v0, v1, v2, with
    g = (dx01, dy01, dx20, dy20) / area and (x0, y0) = vertex 0 minus the pixel centre."""
    d01 = v0 - v1
    d20 = v2 - v0
    ddx = d01 * g[3] - d20 * g[1]
    ddy = d20 * g[0] - d01 * g[2]
    return wp.vec3(v0 - (ddx * x0 + ddy * y0), ddx, ddy)


@wp.func
def store(a: wp.vec4, b: wp.vec4, c: wp.vec4, x: wp.vec3i, y: wp.vec3i, pa: wp.vec3,
          pb: wp.vec3, pc: wp.vec3, box: wp.vec4i, ident: wp.uint32,
          out: wp.array(dtype=ScreenTriangle), planes: wp.array(dtype=Planes), slot: int):
    """Set up one visible piece: window vertices a, b, c (snapped x, y); world positions pa,
    pb, pc; the resolve planes only where planes has room (not for a depth-only pass)."""
    t = ScreenTriangle()
    t.x = x
    t.y = y
    t.box = box
    x0 = b[0] - 0.5
    y0 = b[1] - 0.5
    dx01 = b[0] - a[0]
    dy01 = b[1] - a[1]
    dx20 = c[0] - b[0]
    dy20 = c[1] - b[1]
    ooa = 1.0 / (dx01 * dy20 - dy01 * dx20)
    g = wp.vec4(dx01 * ooa, dy01 * ooa, dx20 * ooa, dy20 * ooa)
    t.depth = plane(b[2], a[2], c[2], g, x0, y0)
    t.ident = ident
    out[slot] = t
    if slot < planes.shape[0]:
        planes[slot] = wp.matrix_from_rows(
            plane(b[3], a[3], c[3], g, x0, y0),
            plane(pb[0] * b[3], pa[0] * a[3], pc[0] * c[3], g, x0, y0),
            plane(pb[1] * b[3], pa[1] * a[3], pc[1] * c[3], g, x0, y0),
            plane(pb[2] * b[3], pa[2] * a[3], pc[2] * c[3], g, x0, y0),
        )


@wp.func
def setup_clipped(
    face: int,
    clipmask: int,
    c0: wp.vec4,
    c1: wp.vec4,
    c2: wp.vec4,
    positions: wp.array(dtype=wp.vec3),
    width: int,
    height: int,
    target: wp.vec4i,
    out: wp.array(dtype=ScreenTriangle),
    planes: wp.array(dtype=Planes),
    counts: wp.array(dtype=wp.int32),
    first: wp.array(dtype=wp.int32),
    segment: int,
    capacity: int,
):
    """Clip a triangle that crosses planes of clipmask and set up its fan's visible pieces in
    consecutive slots (first[face] the first of them); width and height: the whole image's,
    target: the pixels drawn (see bounds)."""
    half = wp.vec2(float(width) * 0.5, float(height) * 0.5)
    poly = Polygon()
    for k in range(3):
        c = c0
        if k == 1:
            c = c1
        elif k == 2:
            c = c2
        p = positions[3 * face + k]
        poly[k] = Vertex(c[0], c[1], c[2], c[3], p[0], p[1], p[2], 1.0)
    poly, n = clip_polygon(poly, clipmask)
    wins = Windows()
    for i in range(n):
        if poly[i][7] != 0.0:
            wins[i] = window(clip_position(poly[i]), half)
        else:
            wins[i] = window_clipped(clip_position(poly[i]), half)
    pieces = wp.int32(0)
    for i in range(2, n):
        x, y, finite = snapped(wins[i - 1], wins[i], wins[0])
        box = bounds(x, y, finite, target)
        if box[0] <= box[1]:
            pieces += 1
    if pieces > 0:
        base = wp.atomic_add(counts, segment, pieces)
        if base + pieces <= capacity:
            first[face] = segment * capacity + base
            piece = wp.int32(0)
            ident = wp.uint32(face) << wp.uint32(SUB_BITS)
            for i in range(2, n):
                x, y, finite = snapped(wins[i - 1], wins[i], wins[0])
                box = bounds(x, y, finite, target)
                if box[0] <= box[1]:
                    store(wins[i - 1], wins[i], wins[0], x, y, world_position(poly[i - 1]),
                          world_position(poly[i]), world_position(poly[0]), box,
                          ident | wp.uint32(piece), out, planes,
                          segment * capacity + base + piece)
                    piece += 1


@wp.kernel
def setup(
    camera: Camera,
    positions: wp.array(dtype=wp.vec3),
    width: int,
    height: int,
    target: wp.vec4i,
    out: wp.array(dtype=ScreenTriangle),
    planes: wp.array(dtype=Planes),
    counts: wp.array(dtype=wp.int32),
    first: wp.array(dtype=wp.int32),
    segment: int,
    capacity: int,
    start: int,
):
    """Transform one triangle, clip it against the view volume, set up its visible pieces.

    The pieces go to consecutive slots of this segment, first[face] the first of them; the
    count goes on past capacity, so that the host sees an overflow and retries with more room.
    A triangle inside the view volume is drawn as given (not as a fan). width and height are
    the whole image's; target (xmin, xmax, ymin, ymax) the pixels of it drawn (a tile's), so
    a tile sees exactly the window coordinates and planes of the whole image.
    """
    face = wp.tid() + start
    c0 = vertex(positions[3 * face], camera)
    c1 = vertex(positions[3 * face + 1], camera)
    c2 = vertex(positions[3 * face + 2], camera)
    m0 = outcode(c0)
    m1 = outcode(c1)
    m2 = outcode(c2)
    if (m0 & m1 & m2) != 0:
        return
    clipmask = m0 | m1 | m2
    if clipmask != 0:
        setup_clipped(face, clipmask, c0, c1, c2, positions, width, height, target, out,
                      planes, counts, first, segment, capacity)
        return
    half = wp.vec2(float(width) * 0.5, float(height) * 0.5)
    a = window(c0, half)
    b = window(c1, half)
    c = window(c2, half)
    x, y, finite = snapped(a, b, c)
    box = bounds(x, y, finite, target)
    if box[0] > box[1]:
        return
    slot = wp.atomic_add(counts, segment, 1)
    if slot < capacity:
        first[face] = segment * capacity + slot
        store(a, b, c, x, y, positions[3 * face], positions[3 * face + 1], positions[3 * face + 2],
              box, wp.uint32(face) << wp.uint32(SUB_BITS), out, planes,
              segment * capacity + slot)
