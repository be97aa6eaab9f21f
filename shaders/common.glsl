// Shared helpers for semap's compute shaders.
//
// Dispatch convention: 1-D work is laid out on a 2-D grid of workgroups because
// maxComputeWorkGroupCount[0] is often only 65535; the host (gpu::Grid) picks x and y, and a
// kernel recovers its linear workgroup index here. Groups past the end return at once, as a
// whole workgroup, so no barrier is left waiting.
#ifndef SEMAP_COMMON_GLSL
#define SEMAP_COMMON_GLSL

uint linearWorkgroupIndex() {
  return gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
}

// Element type of the templated kernels, chosen at compile time by -DSEMAP_TYPE_U32 or
// -DSEMAP_TYPE_F32 (cmake: semap_add_shader(... DEFINES ...)).
#if defined(SEMAP_TYPE_U32)
#define ELEM uint
#define ELEM_ZERO 0u
#define ELEM_MIN_IDENTITY 0xffffffffu
#define ELEM_MAX_IDENTITY 0u
#elif defined(SEMAP_TYPE_F32)
#define ELEM float
#define ELEM_ZERO 0.0
#define ELEM_MIN_IDENTITY uintBitsToFloat(0x7f800000u)
#define ELEM_MAX_IDENTITY uintBitsToFloat(0xff800000u)
#endif

#endif
