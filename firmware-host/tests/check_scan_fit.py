#!/usr/bin/env python3
"""Checks a fitted scan template written by ssm-host against the kernel called directly through
the Python binding (abi/python/ssm.py): the same model fitted to the same cloud (read back from
the PLY ssm-host wrote, so the same float32 points) with ssm_fit_surface's defaults -> the STL's
triangles must carry exactly the fitted vertices (float32 bit patterns) in the model's triangle
order. With --truth (make_scan_cloud.py's instance) also compares the fit with the instance the
scan was sampled from: the surface distance between the two meshes (ssm_surface_distance, both
ways, area-weighted; fails when the average symmetric one exceeds --max-surface-distance) and
the vertex error (which also counts sliding along the surface: a point cloud does not fix the
correspondence, only the surface).
usage: check_scan_fit.py MODEL.ssm CLOUD.ply FITTED.stl [--roi R1,R2] [--max-iterations N]
                         [--truth FILE --max-surface-distance MM]"""
import argparse
import os
import struct
import sys

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "abi", "python"))
import ssm  # noqa: E402


def read_ascii_ply(path):
    """x y z of the vertices of an ASCII PLY (the scan files ssm-host writes), (n, 3) float32."""
    lines = open(path).read().split("\n")
    assert lines[0] == "ply" and lines[1] == "format ascii 1.0", lines[:2]
    end = lines.index("end_header")
    count = next(int(l.split()[2]) for l in lines[:end] if l.startswith("element vertex"))
    points = [[float(v) for v in line.split()[:3]] for line in lines[end + 1:end + 1 + count]]
    # As float32, the type ssm-host reads and fits.
    return np.array(points, dtype=np.float32).reshape(-1, 3)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("model")
    parser.add_argument("cloud")
    parser.add_argument("stl")
    parser.add_argument("--roi", default="")
    parser.add_argument("--max-iterations", type=int, default=0)
    parser.add_argument("--truth")
    parser.add_argument("--max-surface-distance", type=float, default=0.0)
    args = parser.parse_args()
    points = read_ascii_ply(args.cloud)
    data = open(args.model, "rb").read()
    # The library's default fit capacity, not the host's per-scan one: the result must not
    # depend on it.
    arena = ssm.model_memory_required(data, ssm.FIT_DEFAULT_MAX_POINTS) + (1 << 20)
    with ssm.Context(arena_bytes=arena, thread_count=1) as context:
        model = ssm.Model(context, data, max_fit_points=ssm.FIT_DEFAULT_MAX_POINTS)
        triangles = model.triangles()
        roi = None
        if args.roi:
            regions = model.regions()
            roi = np.zeros(model.point_count, np.uint8)
            for name in args.roi.split(","):
                roi[regions[name]] = 1
        options = ssm.fit_options_default()
        if args.max_iterations:
            options.max_iterations = args.max_iterations
        _, vertices, result = model.fit_surface(points, roi=roi, options=options)
        model.close()
    stl = open(args.stl, "rb").read()
    count = struct.unpack_from("<I", stl, 80)[0]
    assert count == len(triangles), (count, len(triangles))
    assert len(stl) == 84 + 50 * count, len(stl)
    # The STL's triangles: normal, three corners, attribute (little-endian float32 / uint16).
    record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
    corners = np.frombuffer(stl, dtype=record, count=count, offset=84)["corners"]
    exact = vertices  # float32, as the STL stores them
    mismatch = np.argwhere(corners != exact[triangles])
    assert len(mismatch) == 0, ("triangle, corner, axis", mismatch[0], corners[tuple(mismatch[0])])
    line = ("fitted STL matches the kernel: %d triangles, %d points, %d iterations, target->model mean "
            "%.4f mm, model->target mean %.4f mm" % (count, len(points), result.iterations,
                                                     result.target_to_model.mean,
                                                     result.model_to_target.mean))
    if args.truth:
        raw = open(args.truth, "rb").read()
        truth = np.frombuffer(raw, dtype="<f4").reshape(-1, 3)
        assert truth.shape == exact.shape, (truth.shape, exact.shape)
        errors = np.linalg.norm(exact.astype(np.float64) - truth, axis=1)  # in double precision
        with ssm.Context(arena_bytes=1 << 25, thread_count=1) as context:
            fitted_scene = ssm.Scene(context, exact, triangles)
            truth_scene = ssm.Scene(context, truth, triangles)
            report, _, _ = ssm.surface_distance(fitted_scene, truth_scene)
            fitted_scene.close()
            truth_scene.close()
        line += ("; against the sampled instance: surface distance fitted->truth mean %.4f max %.4f, "
                 "truth->fitted mean %.4f max %.4f, ASD %.4f mm; vertex error mean %.4f max %.4f mm" %
                 (report.a_to_b.mean, report.a_to_b.max, report.b_to_a.mean, report.b_to_a.max,
                  report.average_symmetric, sum(errors) / len(errors), max(errors)))
        if args.max_surface_distance > 0:
            assert report.average_symmetric < args.max_surface_distance, (report.average_symmetric,
                                                                          args.max_surface_distance)
    print(line)


if __name__ == "__main__":
    main()
