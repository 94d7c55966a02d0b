#version 450 core
// Ambient occlusion of the frame's M spiral directions, exactly mfpipe.conventions.ssao_reference:
//   C, n the pixel's world position and normal, t1 = normalize((-n.y, n.x, 0)) where
//   |n.z| < 0.9, else normalize((0, -n.z, n.y)); t2 = n x t1;
//   sample j's direction w = (a t1 + b t2) + c n, (a, b, c) from a per-frame table computed on
//   the CPU as the reference computes it, one row per sample and one column per whole degree
//   of the pixel's rotation (3x ^ (y + x y)) * 10 mod 360 (uint math);
//   points X_k = C + ((k + 0.5) step) w, k < STEPS, with (k + 0.5) step c > bias;
//   X_k is occluded where d_X > 0, its pixel (x, y) + floor((s(X) - s(C)) + 0.5) (s = proj_scale
//   (view_x, view_y) . [p, 1] / d) is on screen and shows a surface point Q with d_Q < d_X,
//   d_X - d_Q < radius and (Q - C).n > bias; a direction is blocked when any point is;
//   ao = clamp(1 - (intensity blocked) / M, 0, 1); background: ao = 1.
// Sums are written out in the reference's order; precise keeps them from being fused.

uniform sampler2D position_map;  // xyz world position, w = face index + 1 (0: background)
uniform vec4 view_x;          // rows 0 to 2 of V
uniform vec4 view_y;
uniform vec4 view_z;
uniform float proj_scale;
uniform float step_length;    // radius / STEPS
uniform float radius;
uniform float bias;
uniform float intensity;
uniform sampler2D directions;    // 360 x M: (a, b, c, 0) for k degrees, sample j
uniform ivec2 origin;         // the image pixel of the target's pixel (0, 0): a tile's window
uniform ivec2 image_size;     // the image's size; (x, y) and off screen are the image's

out float ao;

#include "faces.glsl"

float row(vec4 r, vec3 p) {
    precise float s = ((r.x * p.x + r.y * p.y) + r.z * p.z) + r.w;
    return s;
}

float dot3(vec3 a, vec3 b) {
    precise float s = (a.x * b.x + a.y * b.y) + a.z * b.z;
    return s;
}

bool occluded(vec3 c, vec3 n, vec3 w, float up, vec2 centre, ivec2 pixel, vec2 low, vec2 high) {
    for (int k = 0; k < STEPS; ++k) {
        precise float t = (float(k) + 0.5) * step_length;
        if (!(t * up > bias)) {
            continue;
        }
        precise vec3 p = c + t * w;
        float d = -row(view_z, p);
        precise vec2 s = vec2(proj_scale * row(view_x, p) / d, proj_scale * row(view_y, p) / d);
        vec2 q = vec2(pixel) + floor((s - centre) + 0.5);
        if (!(d > 0.0 && all(greaterThanEqual(q, low)) && all(lessThan(q, high)))) {
            continue;
        }
        vec4 other = texelFetch(position_map, ivec2(q), 0);
        float dq = -row(view_z, other.xyz);
        if (other.w != 0.0 && dq < d && d - dq < radius && dot3(other.xyz - c, n) > bias) {
            return true;
        }
    }
    return false;
}

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec4 centre = texelFetch(position_map, pixel, 0);
    if (centre.w == 0.0) {
        ao = 1.0;
        return;
    }
    vec3 c = centre.xyz;
    vec3 n = surface_normal(int(centre.w) - 1, c);
    float d = -row(view_z, c);
    precise vec2 screen = vec2(proj_scale * row(view_x, c) / d, proj_scale * row(view_y, c) / d);
    vec3 e = abs(n.z) < 0.9 ? vec3(-n.y, n.x, 0.0) : vec3(0.0, -n.z, n.y);
    vec3 t1 = e / sqrt(dot3(e, e));
    precise vec3 t2 = vec3(n.y * t1.z - n.z * t1.y, n.z * t1.x - n.x * t1.z, n.x * t1.y - n.y * t1.x);
    uint x = uint(pixel.x + origin.x);
    uint y = uint(pixel.y + origin.y);
    int degrees = int((((3u * x) ^ (y + x * y)) * 10u) % 360u);
    vec2 size = vec2(textureSize(position_map, 0));
    vec2 low = max(vec2(0.0), vec2(-origin));
    vec2 high = min(size, vec2(image_size - origin));
    int count = 0;
    for (int j = 0; j < M; ++j) {
        vec4 abc = texelFetch(directions, ivec2(degrees, j), 0);
        precise vec3 w = (abc.x * t1 + abc.y * t2) + abc.z * n;
        if (occluded(c, n, w, abc.z, screen, pixel, low, high)) {
            count += 1;
        }
    }
    ao = clamp(1.0 - (intensity * float(count)) / float(M), 0.0, 1.0);
}
