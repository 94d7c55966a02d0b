#version 450 core
// A tile's G-buffer, rasterized in the whole image's viewport (an attachment-less framebuffer
// of the image's size, scissored to the tile's window) so that coverage, depth and the
// interpolated position are the image's bits; the depth test and the position write are
// done here on the tile's images, in three draws (STAGE, a uniform):
//   0: depth_bits = max(depth_bits, bits(z)), the nearest depth (reversed-Z: the greatest);
//   1: where z is that depth, winner = min(winner, primitive), the first drawn of a tie (as
//      the depth test GREATER keeps the first);
//   2: the winner writes (world position, face index + 1).
// z <= 0 fails, as GREATER against the cleared 0 does.

uniform int stage;
uniform ivec2 origin;  // the image pixel of the tile's pixel (0, 0)

layout(r32ui, binding = 0) uniform uimage2D depth_bits;
layout(r32ui, binding = 1) uniform uimage2D winner;
layout(rgba32f, binding = 2) uniform writeonly image2D position_out;

smooth in vec3 v_position;

void main() {
    if (!(gl_FragCoord.z > 0.0)) {
        return;
    }
    ivec2 pixel = ivec2(gl_FragCoord.xy) - origin;
    uint z = floatBitsToUint(gl_FragCoord.z);
    if (stage == 0) {
        imageAtomicMax(depth_bits, pixel, z);
        return;
    }
    if (imageLoad(depth_bits, pixel).r != z) {
        return;
    }
    uint primitive = uint(gl_PrimitiveID);
    if (stage == 1) {
        imageAtomicMin(winner, pixel, primitive);
    } else if (imageLoad(winner, pixel).r == primitive) {
        imageStore(position_out, pixel, vec4(v_position, float(gl_PrimitiveID + 1)));
    }
}
