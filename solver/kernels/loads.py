"""One 16-byte load per packed marker record in the pair loops.

A pair loop reads a few attributes of each of ~270 candidates and ~81 neighbours per marker. Kept
as separate float32 arrays (and vec3 arrays, which Warp reads one float at a time), that is about
1600 load instructions per marker and pass. Packed four floats a record (solver.state) and read as
one ld.global.nc.v4.f32 (CUDA's __ldg on a float4), it is about 500: on an H200 the rate
evaluation at 1e6 markers went from 3.20 to 2.63 ms per stage with the rates bitwise unchanged
(reports/benchmarks/h200_packed_records_mask_before_after.json). On a CPU the record is read as
it is. Only arrays that the launching kernel does not write may be read this way (the
read-only data path may hold stale copies of what a kernel writes).
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

_LOAD_SNIPPET = """
#if defined(__CUDA_ARCH__)
    const float4 f = __ldg(reinterpret_cast<const float4*>(records.data) + i);
    return wp::vec4(f.x, f.y, f.z, f.w);
#else
    return records.data[i];
#endif
"""


@wp.func_native(_LOAD_SNIPPET)
def load_record(records: wp.array(dtype=wp.vec4), i: int) -> wp.vec4:
    """records[i] of a contiguous vec4 array that the calling kernel does not write, in one load."""
    ...


@wp.func
def record_position(record: wp.vec4) -> wp.vec3:
    """The vector part (first three floats) of a packed record."""
    return wp.vec3(record[0], record[1], record[2])
