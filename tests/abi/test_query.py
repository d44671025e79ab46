"""Python tests of the query engine through the C ABI (ssm.Scene)."""
import ctypes
import math
import random
import unittest

import numpy as np

import ssm


def cube(size=1.0, offset=0.0):
    """Axis-aligned cube [offset, offset + size]^3, 12 triangles, outward counter-clockwise."""
    v = []
    for z in (0, 1):
        for y in (0, 1):
            for x in (0, 1):
                v.append([offset + size * x, offset + size * y, offset + size * z])
    t = [[0, 2, 1], [1, 2, 3],  [4, 5, 6], [5, 7, 6],  [0, 1, 4], [1, 5, 4],
         [2, 6, 3], [3, 6, 7],  [0, 4, 2], [2, 4, 6],  [1, 3, 5], [3, 7, 5]]
    return np.array(v, np.float32), np.array(t, np.uint32)


class SceneBasics(unittest.TestCase):
    def setUp(self):
        self.context = ssm.Context(arena_bytes=1 << 22, thread_count=2)
        vertices, triangles = cube()
        self.scene = ssm.Scene(self.context, vertices, triangles)

    def tearDown(self):
        self.scene.close()
        self.context.close()

    def test_info(self):
        info = self.scene.info()
        self.assertEqual((info.vertex_count, info.triangle_count, info.closed), (8, 12, 1))
        self.assertAlmostEqual(info.surface_area, 6.0, places=6)
        self.assertGreater(info.embree_bytes, 0)
        self.assertGreaterEqual(info.embree_peak_bytes, info.embree_bytes)

    def test_closest_points_analytic(self):
        points = [[0.5, 0.5, 2.0], [-1.0, -1.0, -1.0], [0.5, 0.5, 0.4], [1.0, 1.0, 1.0]]
        closest, triangles, bary, distances = self.scene.closest_points(points)
        self.assertEqual((closest.shape, closest.dtype), ((4, 3), np.float32))
        self.assertEqual((triangles.shape, triangles.dtype), ((4,), np.uint32))
        self.assertEqual((bary.shape, distances.shape, distances.dtype), ((4, 3), (4,), np.float32))
        self.assertAlmostEqual(distances[0], 1.0, places=6)
        np.testing.assert_array_equal(closest[0], [0.5, 0.5, 1.0])
        self.assertAlmostEqual(distances[1], math.sqrt(3), places=6)
        np.testing.assert_array_equal(closest[1], [0.0, 0.0, 0.0])
        self.assertAlmostEqual(distances[2], 0.4, places=6)
        self.assertEqual(distances[3], 0.0)
        for i in range(4):
            self.assertAlmostEqual(sum(bary[i].astype(np.float64)), 1.0, places=6)
            self.assertLess(triangles[i], 12)
        _, _, _, signed = self.scene.closest_points(points, signed=True)
        self.assertAlmostEqual(signed[2], -0.4, places=6)
        self.assertAlmostEqual(signed[0], 1.0, places=6)
        _, missed, _, far = self.scene.closest_points([[5, 5, 5]], max_distance=1.0)
        self.assertEqual(missed[0], ssm.INVALID_ID)
        self.assertEqual(far[0], float("inf"))

    def test_rays(self):
        t, triangles, _, hit_points = self.scene.first_hits([[0.5, 0.5, 3.0], [5, 5, 5]],
                                                            [[0, 0, -1], [0, 0, 1]])
        self.assertAlmostEqual(t[0], 2.0, places=6)
        self.assertAlmostEqual(hit_points[0, 2], 1.0, places=6)
        self.assertEqual(t[1], float("inf"))
        self.assertEqual(triangles[1], ssm.INVALID_ID)
        # Through the cube's diagonal: it enters and leaves exactly at corner vertices.
        thickness, crossings, unresolved = self.scene.thickness(
            [[0.25, 0.5, -1.0], [-1.0, -1.0, -1.0], [0.5, 0.5, 0.5]],
            [[0, 0, 1], [1, 1, 1], [1, 0, 0]])
        self.assertAlmostEqual(thickness[0], 1.0, places=5)
        self.assertEqual(crossings[0], 2)
        self.assertAlmostEqual(thickness[1], math.sqrt(3), places=5)
        self.assertAlmostEqual(thickness[2], 0.5, places=5)
        self.assertEqual(unresolved, 0)
        ts, tris = self.scene.all_hits([0.5, 0.5, -1.0], [0, 0, 1])
        self.assertEqual(len(ts), 2)
        self.assertAlmostEqual(ts[0], 1.0, places=6)
        self.assertAlmostEqual(ts[1], 2.0, places=6)
        with self.assertRaises(ssm.SsmError) as caught:
            self.scene.all_hits([0.5, 0.5, -1.0], [0, 0, 1], capacity=1)
        self.assertEqual(caught.exception.status, ssm.ERROR_BUFFER_TOO_SMALL)

    def test_surface_distance(self):
        bigger = ssm.Scene(self.context, *cube(size=3.0, offset=-1.0))
        report, per_a, per_b = ssm.surface_distance(self.scene, bigger)
        self.assertEqual(report.a_to_b.vertex_count, 8)
        self.assertEqual((per_a.shape, per_b.shape), ((8,), (8,)))
        for d in per_a:  # small cube's corners to the nearest face of the big cube
            self.assertAlmostEqual(d, 1.0, places=5)
        for d in per_b:  # big cube's corners to the small cube's corners
            self.assertAlmostEqual(d, math.sqrt(3), places=5)
        self.assertAlmostEqual(report.a_to_b.max, 1.0, places=5)
        self.assertAlmostEqual(report.average_symmetric,
                               (6 * 1.0 + 54 * report.b_to_a.mean) / 60, places=5)
        self.assertEqual(report.max_symmetric, max(report.a_to_b.max, report.b_to_a.max))
        self.assertAlmostEqual(report.b_to_a.area, 54.0, places=4)
        bigger.close()

    def test_bad_inputs_name_the_problem(self):
        L = ssm.lib
        out = (ctypes.c_float * 3)()
        floats = lambda values: ssm.c_pointer(np.array(values, np.float32))
        status = L.ssm_scene_closest_points(self.scene.handle, floats([0, float("nan"), 0]),
                                            1, float("inf"), 0, None, None, None, out)
        self.assertEqual(status, ssm.ERROR_NON_FINITE)
        self.assertIn("point 0", self.context.last_error())
        status = L.ssm_scene_closest_points(self.scene.handle, None, 4, float("inf"), 0,
                                            None, None, None, None)
        self.assertEqual(status, ssm.ERROR_NULL_ARGUMENT)
        status = L.ssm_scene_closest_points(self.scene.handle, floats([0, 0, 0]), 1, -1.0, 0,
                                            None, None, None, None)
        self.assertEqual(status, ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("max_distance", self.context.last_error())
        status = L.ssm_scene_first_hits(self.scene.handle, floats([0, 0, 0]),
                                        floats([0, 0, 0]), 1, float("inf"), out, None, None,
                                        None)
        self.assertEqual(status, ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("direction 0 is zero", self.context.last_error())
        handle = ctypes.c_void_p()
        status = L.ssm_scene_create(self.context.handle, floats([0, 0, 0, 1, 0, 0, 0, 1, 0]),
                                    3, ssm.c_pointer(np.array([0, 1, 7], np.uint32)), 1, None,
                                    ctypes.byref(handle))
        self.assertEqual(status, ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("refers to vertex 7", self.context.last_error())
        for name, args in [("ssm_scene_destroy", [None]), ("ssm_scene_get_info", [None, None]),
                           ("ssm_scene_closest_points", [None, None, 0, 0, 0, None, None, None, None]),
                           ("ssm_scene_first_hits", [None, None, None, 0, 1, None, None, None, None]),
                           ("ssm_scene_thickness", [None, None, None, 0, None, None, None]),
                           ("ssm_scene_all_hits", [None, None, None, None, None, 0, None]),
                           ("ssm_surface_distance", [None, None, None, None, None, None, None]),
                           ("ssm_scene_options_default", [None]),
                           ("ssm_scene_memory_required", [None, 0, 0, None, None]),
                           ("ssm_scene_create", [None, None, 0, None, 0, None, None])]:
            self.assertEqual(getattr(L, name)(*args), ssm.ERROR_NULL_ARGUMENT, name)
            self.assertIn("NULL", ssm.last_error(), name)

    def test_open_mesh_refuses_signed_and_thickness(self):
        vertices, triangles = cube()
        open_scene = ssm.Scene(self.context, vertices, triangles[:-2])
        self.assertEqual(open_scene.info().closed, 0)
        with self.assertRaises(ssm.SsmError) as caught:
            open_scene.thickness([[0.5, 0.5, -1]], [[0, 0, 1]])
        self.assertEqual(caught.exception.status, ssm.ERROR_UNSUPPORTED)
        self.assertIn("closed mesh", caught.exception.message)
        open_scene.close()

    def test_memory_budget(self):
        options = ssm.scene_options_default()
        options.memory_budget_bytes = 64
        vertices, triangles = cube()
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.Scene(self.context, vertices, triangles, options)
        self.assertEqual(caught.exception.status, ssm.ERROR_OUT_OF_MEMORY)
        self.assertIn("memory budget", caught.exception.message)
        memory = ssm.SceneMemory(struct_size=ctypes.sizeof(ssm.SceneMemory))
        ssm._check(ssm.lib.ssm_scene_memory_required(self.context.handle, 8, 12, None,
                                                     ctypes.byref(memory)))
        self.assertGreater(memory.arena_bytes, 0)
        self.assertGreater(memory.embree_peak_bytes, memory.embree_steady_bytes)

    def test_ring_certificates_give_the_same_answers(self):
        options = ssm.scene_options_default()
        self.assertEqual(options.ring_certificates, 0)
        options.ring_certificates = 1
        vertices, triangles = cube()
        certified = ssm.Scene(self.context, vertices, triangles, options)
        plain = ssm.Scene(self.context, vertices, triangles)
        # 2,000 points near the cube's faces, edges and corners: enough for the sorted, hinted
        # batch path, where the certificates apply.
        rng = random.Random(4)
        points = []
        for _ in range(2000):
            p = [rng.choice([rng.uniform(0, 1), rng.uniform(-0.05, 0.05), rng.uniform(0.95, 1.05)])
                 for _ in range(3)]
            points.append(p)
        for with_certificates, without in zip(certified.closest_points(points),
                                              plain.closest_points(points)):
            np.testing.assert_array_equal(with_certificates, without)
        options.ring_certificates = 7
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.Scene(self.context, vertices, triangles, options)
        self.assertEqual(caught.exception.status, ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("ring_certificates 7", caught.exception.message)
        certified.close()
        plain.close()

    def test_destroy_twice_and_context_destroy_releases_scenes(self):
        extra = ssm.Scene(self.context, *cube())
        handle = extra.handle
        extra.close()
        self.assertEqual(ssm.lib.ssm_scene_destroy(handle), ssm.ERROR_INVALID_HANDLE)
        self.assertIn("destroyed", ssm.last_error())
        leftover = ssm.Scene(self.context, *cube())
        self.context.close()  # releases leftover and self.scene
        self.assertEqual(ssm.lib.ssm_scene_destroy(leftover.handle), ssm.ERROR_INVALID_HANDLE)


if __name__ == "__main__":
    unittest.main()
