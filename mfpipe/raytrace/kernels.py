"""The ray tracer's warp kernel: per pixel, primary rays, then shadow and occlusion rays per hit.

Written from mfpipe.conventions alone (nothing of the rasterizers' transforms, raster or shade
code). Per pixel (window x, y, row 0 at the bottom) and primary ray k:

* sub-pixel point (x + u, y + v) with (u, v) the rotated table point k (anti-aliasing: the
  pixel box, the box filter's exact coverage in the limit) or (0.5, 0.5) (the pixel centre);
* the pinhole direction ``D = x_ndc tan_x side + y_ndc tan_y up - back`` and, with a lens of
  radius R (the depth-of-field rule's coc * focal distance), a lens point ``L = R disc(p)``
  in the view plane (p the table point paired with k, see partner, rotated): the ray runs
  from ``eye + L`` through ``eye + f D``, the point on the focal plane (view depth f) that
  the pinhole ray meets (the thin lens);
* the nearest front face (back faces are passed through: the rasterizers cull them; a face
  wound both ways shows its front, mfpipe.raytrace.scene); its normal n (the face normal, or
  on a smooth face the corners' normals interpolated at the hit's barycentrics) and albedo;
  the background colour where no front face is hit;
* ``rgb = albedo (ambient ao + intensity E)``: E the mean over light samples of
  ``max(n . l_j, 0) V(P, l_j)`` (V = 1 when no face lies along l_j from P; without shadows
  V = 1 and l the light's axis), ao the ambient occlusion of the mfpipe.raytrace docstring;
* with a distance blend (Blend), ``rgb = colour + f(d) (rgb - colour)``, d the hit's distance
  from the eye and f tabulated by the effect's rule (linear between its entries).

Rays start a small offset along n off the surface, so a surface never hits itself.
"""

from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})

NO_HIT = 1.0e30
"""Ray length that reaches everything (the scene's far plane is fitted to clip nothing)."""
FRONT_FACE_TRIES = 8
"""Back faces a primary ray passes through before it gives up (and sees the background)."""


@wp.struct
class Camera:
    """Pinhole or thin-lens camera in the scene's local frame."""

    eye: wp.vec3
    side: wp.vec3
    up: wp.vec3
    back: wp.vec3
    tan_x: float
    tan_y: float
    width: int
    height: int
    jitter: int
    focal: float
    lens_radius: float


@wp.struct
class Light:
    """Directional light: axis, disc basis, tan(angular radius), shadows on or off, shading."""

    axis: wp.vec3
    t1: wp.vec3
    t2: wp.vec3
    spread: float
    shadows: int
    intensity: float
    ambient: float


@wp.struct
class Occlusion:
    """Ambient occlusion of a radius: on or off, radius, bias, intensity."""

    enabled: int
    radius: float
    bias: float
    intensity: float


@wp.struct
class Blend:
    """A blend of every hit's colour towards colour by a factor f of its distance d from the eye:
    on or off, the colour, f at d = k * step (k = 0, 1, ...; the last entry beyond)."""

    enabled: int
    colour: wp.vec3
    factor: wp.array(dtype=float)
    step: float


PCG_MULTIPLIER = wp.constant(wp.uint32(747796405))
PCG_INCREMENT = wp.constant(wp.uint32(2891336453))
PCG_OUTPUT = wp.constant(wp.uint32(277803737))


@wp.func
def pcg(v: wp.uint32) -> wp.uint32:
    """PCG-RXS-M-XS integer hash (O'Neill), uint32 wrap-around."""
    state = v * PCG_MULTIPLIER + PCG_INCREMENT
    word = ((state >> ((state >> wp.uint32(28)) + wp.uint32(4))) ^ state) * PCG_OUTPUT
    return (word >> wp.uint32(22)) ^ word


@wp.func
def unit(h: wp.uint32) -> float:
    """A hash as a float in [0, 1): its top 24 bits over 2^24 (exact in float32)."""
    return float(h >> wp.uint32(8)) * (1.0 / 16777216.0)


@wp.func
def shift(seed: int, stream: int, pixel: int, k: int) -> wp.vec2:
    """The toroidal shift of one table for one pixel and primary ray (uniform in [0, 1)^2)."""
    h = pcg(pcg(pcg(wp.uint32(seed) + wp.uint32(stream)) + wp.uint32(pixel)) + wp.uint32(k))
    return wp.vec2(unit(h), unit(pcg(h)))


@wp.func
def coprime(a: int, b: int) -> bool:
    """Whether gcd(a, b) = 1 (Euclid)."""
    x = wp.int32(a)
    y = wp.int32(b)
    while y != 0:
        t = x % y
        x = y
        y = t
    return x == 1


@wp.func
def partner(seed: int, pixel: int, k: int, count: int) -> int:
    """The lens point paired with sub-pixel point k of a pixel: k -> (a k + b) mod count, a
    bijection with a (coprime to count) and b hashed per pixel, so that the two tables'
    points are paired differently in every pixel (never lens point k with pixel point k)."""
    h = pcg(pcg(wp.uint32(seed) + wp.uint32(4)) + wp.uint32(pixel))
    a = wp.int32(h % wp.uint32(count))
    while not coprime(a, count):
        a = a + 1
    b = wp.int64(pcg(h) % wp.uint32(count))
    return wp.int32((wp.int64(a) * wp.int64(k) + b) % wp.int64(count))


@wp.func
def rotate(p: float, s: float) -> float:
    """frac(p + s) for p, s in [0, 1)."""
    q = p + s
    if q >= 1.0:
        q = q - 1.0
    return q


@wp.func
def concentric(u: float, v: float) -> wp.vec2:
    """Shirley-Chiu map of [0, 1)^2 onto the unit disc (area-preserving: uniform on the disc)."""
    a = 2.0 * u - 1.0
    b = 2.0 * v - 1.0
    r = wp.float32(0.0)
    phi = wp.float32(0.0)
    if a == 0.0 and b == 0.0:
        return wp.vec2(0.0, 0.0)
    if wp.abs(a) > wp.abs(b):
        r = a
        phi = (wp.pi / 4.0) * (b / a)
    else:
        r = b
        phi = wp.pi / 2.0 - (wp.pi / 4.0) * (a / b)
    return wp.vec2(r * wp.cos(phi), r * wp.sin(phi))


@wp.func
def tangent(n: wp.vec3) -> wp.vec3:
    """A unit vector perpendicular to unit n (Duff et al. 2017, continuous except at n.z = -1)."""
    s = wp.where(n[2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (s + n[2])
    return wp.vec3(1.0 + s * n[0] * n[0] * a, s * n[0] * n[1] * a, -s * n[0])


@wp.func
def occluded_share(
    mesh: wp.uint64,
    p: wp.vec3,
    n: wp.vec3,
    occ: Occlusion,
    table: wp.array(dtype=wp.vec2),
    s: wp.vec2,
    offset: float,
) -> float:
    """The share of cosine-distributed directions w whose ray meets a surface within the radius
    more than bias above p's tangent plane: the estimate of (1/pi) * integral over the
    hemisphere of V_r(w) cos(w, n) dw (see the mfpipe.raytrace docstring)."""
    b1 = tangent(n)
    b2 = wp.cross(n, b1)
    start = p + n * offset
    r2 = occ.radius * occ.radius
    total = wp.float32(0.0)
    for j in range(table.shape[0]):
        q = table[j]
        d = concentric(rotate(q[0], s[0]), rotate(q[1], s[1]))
        c = wp.sqrt(wp.max(1.0 - wp.dot(d, d), 0.0))
        if c > 0.0:
            w = wp.normalize(b1 * d[0] + b2 * d[1] + n * c)
            hit = wp.mesh_query_ray(mesh, start, w, occ.radius + offset)
            if hit.result:
                v = start + w * hit.t - p
                vv = wp.dot(v, v)
                above = wp.dot(v, n) - occ.bias
                if above > 0.0 and vv < r2:
                    total += 1.0
    return total / float(table.shape[0])


@wp.func
def direct(
    mesh: wp.uint64,
    p: wp.vec3,
    n: wp.vec3,
    light: Light,
    table: wp.array(dtype=wp.vec2),
    s: wp.vec2,
    offset: float,
) -> float:
    """Mean over the light's disc of max(n . l, 0) times the visibility of the light along l."""
    if light.shadows == 0:
        return wp.max(wp.dot(n, light.axis), 0.0)
    start = p + n * offset
    total = wp.float32(0.0)
    for j in range(table.shape[0]):
        q = table[j]
        d = concentric(rotate(q[0], s[0]), rotate(q[1], s[1]))
        tilt = light.axis + light.spread * (d[0] * light.t1 + d[1] * light.t2)
        to_light = wp.normalize(tilt)
        cos = wp.dot(n, to_light)
        if cos > 0.0 and not wp.mesh_query_ray_anyhit(mesh, start, to_light, NO_HIT):
            total += cos
    return total / float(table.shape[0])


@wp.func
def blended(blend: Blend, rgb: wp.vec3, distance: float) -> wp.vec3:
    """rgb blended towards the blend's colour by f(distance), f linear between table entries."""
    if blend.enabled == 0:
        return rgb
    x = distance / blend.step
    last = blend.factor.shape[0] - 1
    f = blend.factor[last]
    if x < float(last):
        k = int(x)
        f = blend.factor[k] + (x - float(k)) * (blend.factor[k + 1] - blend.factor[k])
    return blend.colour + f * (rgb - blend.colour)


@wp.func
def smooth_normal(
    corner_normals: wp.array(dtype=wp.vec3), face: int, u: float, v: float
) -> wp.vec3:
    """A smooth face's corner normals interpolated at the hit's barycentrics (warp's: the
    point is u a + v b + (1 - u - v) c)."""
    n = (
        corner_normals[3 * face] * u
        + corner_normals[3 * face + 1] * v
        + corner_normals[3 * face + 2] * (1.0 - u - v)
    )
    return wp.normalize(n)


@wp.func
def pixel_ray(cam: Camera, table: wp.vec2, seed: int, i: int, x: int, y: int) -> wp.vec3:
    """The unnormalised pinhole ray through pixel (x, y) at the table's sub-pixel sample (the
    pixel centre without jitter), scaled to the focal plane when the lens is open."""
    u = wp.float32(0.5)
    v = wp.float32(0.5)
    if cam.jitter != 0:
        s = shift(seed, 0, i, 0)  # one rotation of the whole table per pixel
        u = rotate(table[0], s[0])
        v = rotate(table[1], s[1])
    ndc_x = 2.0 * (float(x) + u) / float(cam.width) - 1.0
    ndc_y = 2.0 * (float(y) + v) / float(cam.height) - 1.0
    pinhole = cam.side * (ndc_x * cam.tan_x) + cam.up * (ndc_y * cam.tan_y) - cam.back
    if cam.lens_radius > 0.0:
        return pinhole * cam.focal
    return pinhole


@wp.func
def lens_point(
    cam: Camera, primary: wp.array(dtype=wp.vec2), seed: int, i: int, k: int
) -> wp.vec3:
    """Ray k's point on the lens disc, from the eye (zero for a pinhole camera)."""
    if cam.lens_radius > 0.0:
        s = shift(seed, 1, i, 0)
        q = primary[partner(seed, i, k, primary.shape[0])]
        d = concentric(rotate(q[0], s[0]), rotate(q[1], s[1])) * cam.lens_radius
        return cam.side * d[0] + cam.up * d[1]
    return wp.vec3(0.0, 0.0, 0.0)


@wp.func
def occlusion(
    mesh: wp.uint64,
    p: wp.vec3,
    n: wp.vec3,
    occ: Occlusion,
    table: wp.array(dtype=wp.vec2),
    s: wp.vec2,
    offset: float,
) -> float:
    """The ambient factor at p: 1 - intensity x occlusion, clamped to [0, 1] (1 without it)."""
    if occ.enabled == 0:
        return 1.0
    share = occluded_share(mesh, p, n, occ, table, s, offset)
    return wp.clamp(1.0 - occ.intensity * share, 0.0, 1.0)


@wp.kernel
def trace(
    mesh: wp.uint64,
    normals: wp.array(dtype=wp.vec3),
    smooth: wp.array(dtype=wp.int32),
    corner_normals: wp.array(dtype=wp.vec3),
    colors: wp.array(dtype=wp.vec3),
    twins: wp.array(dtype=wp.int32),
    cam: Camera,
    light: Light,
    occ: Occlusion,
    blend: Blend,
    primary: wp.array(dtype=wp.vec2),
    light_table: wp.array(dtype=wp.vec2),
    ao_table: wp.array(dtype=wp.vec2),
    background: wp.vec3,
    offset: float,
    seed: int,
    first: int,
    out: wp.array(dtype=wp.vec3),
    hits: wp.array(dtype=int),
):
    """Mean colour of every pixel of a band (flat window index first + tid) over its rays;
    hits counts the primary rays that met a face."""
    i = first + wp.tid()
    x = i % cam.width
    y = i // cam.width
    red = wp.float64(0.0)
    green = wp.float64(0.0)
    blue = wp.float64(0.0)
    count = wp.int32(0)
    for k in range(primary.shape[0]):
        lens = lens_point(cam, primary, seed, i, k)
        origin = cam.eye + lens
        ray = wp.normalize(pixel_ray(cam, primary[k], seed, i, x, y) - lens)
        colour = background
        for _ in range(FRONT_FACE_TRIES):
            hit = wp.mesh_query_ray(mesh, origin, ray, NO_HIT)
            if not hit.result:
                break
            face = hit.face
            if hit.sign <= 0.0:
                face = twins[face]  # the front of a face wound both ways, else -1
            if face >= 0:
                p = origin + ray * hit.t
                n = normals[face]
                if face == hit.face and face < smooth.shape[0] and smooth[face] != 0:
                    n = smooth_normal(corner_normals, face, hit.u, hit.v)
                lit = direct(mesh, p, n, light, light_table, shift(seed, 2, i, k), offset)
                ao = occlusion(mesh, p, n, occ, ao_table, shift(seed, 3, i, k), offset)
                colour = colors[face] * (light.ambient * ao + light.intensity * lit)
                colour = blended(blend, colour, wp.length(p - cam.eye))
                count += 1
                break
            origin = origin + ray * (hit.t + offset)
        red += wp.float64(colour[0])
        green += wp.float64(colour[1])
        blue += wp.float64(colour[2])
    scale = wp.float64(1.0) / wp.float64(primary.shape[0])
    out[i] = wp.vec3(float(red * scale), float(green * scale), float(blue * scale))
    hits[i] = count
