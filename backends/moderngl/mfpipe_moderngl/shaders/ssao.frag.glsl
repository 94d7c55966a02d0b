#version 450 core
// Alchemy ambient obscurance, exactly mfpipe.conventions.ssao_reference (M samples per frame):
//   r_px = radius * proj_scale / d, d = -(V [C, 1]).z
//   phi = a_j + rotation(x, y), rotation = ((3x ^ (y + x y)) * 10 mod 360) degrees (uint math);
//   (cos phi, sin phi) come from a per-frame table computed on the CPU exactly as the numpy
//   reference computes them (float32 a_j + float32 k degrees, then float32 cos and sin), one
//   row per sample j and one column per whole degree k: GLSL's sin and cos have
//   driver-defined precision, and an ulp flips floor() below on some pixels
//   sample pixel (x, y) + floor(alpha_j r_px (cos phi, sin phi) + 0.5); off screen / background: 0
//   v = Q - C, o_j = max(1 - v.v / r^2, 0)^3 max(v.n - bias, 0) / sqrt(v.v + eps r^2),
//   o_j = 0 where v.n - bias <= 0 or v.v >= r^2 (never 0 / 0)
//   ao = clamp(1 - intensity sum_j o_j / M, 0, 1); background: ao = 1

uniform sampler2D position_map;  // xyz world position, w = face index + 1 (0: background)
uniform vec4 view_z;          // row 2 of V
uniform float radius_scale;   // float32(radius * proj_scale)
uniform float radius2;        // radius^2
uniform float epsilon2;       // SSAO_EPSILON * radius^2
uniform float bias;
uniform float intensity;
uniform sampler2D directions;    // 360 x M: (cos phi, sin phi, alpha_j, 0) for k degrees, sample j
uniform ivec2 origin;         // the image pixel of the target's pixel (0, 0): a tile's window
uniform ivec2 image_size;     // the image's size; (x, y) and off screen are the image's

out float ao;

#include "faces.glsl"

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec4 centre = texelFetch(position_map, pixel, 0);
    if (centre.w == 0.0) {
        ao = 1.0;
        return;
    }
    vec3 n = surface_normal(int(centre.w) - 1, centre.xyz);
    float d = -dot(view_z, vec4(centre.xyz, 1.0));
    float r_px = radius_scale / max(d, 1e-30);
    uint x = uint(pixel.x + origin.x);
    uint y = uint(pixel.y + origin.y);
    uint h = ((3u * x) ^ (y + x * y)) * 10u;
    int degrees = int(h % 360u);
    vec2 size = vec2(textureSize(position_map, 0));
    vec2 low = max(vec2(0.0), vec2(-origin));
    vec2 high = min(size, vec2(image_size - origin));
    float total = 0.0;
    for (int j = 0; j < M; ++j) {
        vec4 direction = texelFetch(directions, ivec2(degrees, j), 0);
        vec2 q = vec2(pixel) + floor(direction.z * r_px * direction.xy + 0.5);
        if (any(lessThan(q, low)) || any(greaterThanEqual(q, high))) {
            continue;
        }
        vec4 other = texelFetch(position_map, ivec2(q), 0);
        if (other.w == 0.0) {
            continue;
        }
        vec3 v = other.xyz - centre.xyz;
        float vv = dot(v, v);
        float vn = dot(v, n) - bias;
        if (vn <= 0.0 || vv >= radius2) {
            continue;  // the term is exactly 0; computing it gives 0 / 0 once radius^2 underflows
        }
        float falloff = max(1.0 - vv / radius2, 0.0);
        total += falloff * falloff * falloff * vn / sqrt(vv + epsilon2);
    }
    ao = clamp(1.0 - intensity * total / float(M), 0.0, 1.0);
}
