"""Python tests of the numpy side of abi/python/ssm.py: C-contiguous inputs of the C type reach
the library as they are (the pointer C receives is the array's own buffer), outputs are the
arrays C filled, other inputs are converted once and give the same results, wrong shapes and
ids are refused by name, and the model's arrays are views of the library's own pointers."""
import contextlib
import ctypes
import unittest

import numpy as np

import ssm
import test_fit_surface  # not its TestCase by name: discovery would run it twice here
from test_model import MEAN, small_model
from test_query import cube


@contextlib.contextmanager
def recorded(name):
    """Replaces ssm.lib.<name> by a wrapper that records the addresses of the pointer arguments
    of every call (None for a NULL pointer; other arguments as they are), then calls the C
    function. Yields the list of calls."""
    original = getattr(ssm.lib, name)
    calls = []

    def wrapper(*args):
        calls.append([ctypes.cast(a, ctypes.c_void_p).value
                      if isinstance(a, (ctypes._Pointer, ctypes.c_void_p)) else a for a in args])
        return original(*args)

    setattr(ssm.lib, name, wrapper)
    try:
        yield calls
    finally:
        setattr(ssm.lib, name, original)


def address(array):
    return array.ctypes.data


class SceneArrays(unittest.TestCase):
    def setUp(self):
        self.context = ssm.Context(arena_bytes=1 << 22, thread_count=1)
        self.vertices, self.triangles = cube()
        self.assertEqual((self.vertices.dtype, self.triangles.dtype), (np.float32, np.uint32))
        with recorded("ssm_scene_create") as calls:
            self.scene = ssm.Scene(self.context, self.vertices, self.triangles)
        # context, vertices, vertex_count, triangles, triangle_count, options, out_scene
        self.assertEqual(calls[0][1:5], [address(self.vertices), 8, address(self.triangles), 12])
        rng = np.random.default_rng(3)
        self.points = rng.uniform(-0.5, 1.5, (50, 3)).astype(np.float32)

    def tearDown(self):
        self.scene.close()
        self.context.close()

    def test_closest_points_read_the_input_and_fill_the_outputs_in_place(self):
        self.assertTrue(self.points.flags.c_contiguous)
        with recorded("ssm_scene_closest_points") as calls:
            result = self.scene.closest_points(self.points)
        scene, points, count, _, _, *outputs = calls[0]
        self.assertEqual((points, count), (address(self.points), 50))
        self.assertEqual(outputs, [address(array) for array in result])
        self.assertEqual([a.shape for a in result], [(50, 3), (50,), (50, 3), (50,)])
        self.assertEqual([a.dtype for a in result],
                         [np.float32, np.uint32, np.float32, np.float32])

    def test_a_flat_float32_buffer_reshaped_is_passed_without_a_copy(self):
        flat = self.points.ravel().copy()
        view = flat.reshape(-1, 3)
        self.assertTrue(np.shares_memory(view, flat))
        with recorded("ssm_scene_closest_points") as calls:
            from_view = self.scene.closest_points(view)
        self.assertEqual(calls[0][1], address(flat))
        for a, b in zip(from_view, self.scene.closest_points(self.points)):
            np.testing.assert_array_equal(a, b)

    def test_other_inputs_are_converted_once_and_give_the_same_results(self):
        reference = self.scene.closest_points(self.points)
        wide = np.zeros((50, 6), np.float32)
        wide[:, ::2] = self.points
        strided = wide[:, ::2]  # float32 but not C-contiguous
        self.assertFalse(strided.flags.c_contiguous)
        as_double = self.points.astype(np.float64)
        for other in (as_double, strided, self.points.tolist()):
            with recorded("ssm_scene_closest_points") as calls:
                result = self.scene.closest_points(other)
            if isinstance(other, np.ndarray):
                self.assertNotEqual(calls[0][1], address(other))
            for a, b in zip(result, reference):
                np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(as_double, self.points)  # inputs are not written
        # The mesh as float64 / int64 arrays builds the same scene.
        other_scene = ssm.Scene(self.context, self.vertices.astype(np.float64),
                                self.triangles.astype(np.int64))
        for a, b in zip(other_scene.closest_points(self.points), reference):
            np.testing.assert_array_equal(a, b)
        other_scene.close()

    def test_rays_read_both_inputs_in_place(self):
        origins = np.array([[0.5, 0.5, 3.0], [0.25, 0.5, -1.0]], np.float32)
        directions = np.array([[0, 0, -1], [0, 0, 1]], np.float32)
        with recorded("ssm_scene_first_hits") as calls:
            hits = self.scene.first_hits(origins, directions)
        self.assertEqual(calls[0][1:4], [address(origins), address(directions), 2])
        self.assertEqual(calls[0][5:], [address(array) for array in hits])
        with recorded("ssm_scene_thickness") as calls:
            thickness = self.scene.thickness(origins, directions)
        self.assertEqual(calls[0][1:4], [address(origins), address(directions), 2])
        self.assertEqual(calls[0][4:6], [address(thickness.thickness),
                                         address(thickness.crossings)])
        np.testing.assert_allclose(thickness.thickness, [1.0, 1.0], atol=1e-5)
        origin, direction = origins[1], directions[1]
        with recorded("ssm_scene_all_hits") as calls:
            t, _ = self.scene.all_hits(origin, direction)
        self.assertEqual(calls[0][1:3], [address(origin), address(direction)])
        self.assertEqual(calls[0][3], address(t))  # the first hits of the capacity-long array
        np.testing.assert_allclose(t, [1.0, 2.0], atol=1e-6)

    def test_bool_and_uint8_masks_are_read_in_place_and_nonzero_means_selected(self):
        bigger = ssm.Scene(self.context, *cube(size=3.0, offset=-1.0))
        roi = np.zeros(8, bool)
        roi[[0, 7]] = True
        with recorded("ssm_surface_distance") as calls:
            by_bool = ssm.surface_distance(self.scene, bigger, roi_a=roi)
        self.assertEqual(calls[0][2], address(roi))
        self.assertIsNone(calls[0][3])
        self.assertEqual(calls[0][4:6], [address(by_bool.per_vertex_a),
                                         address(by_bool.per_vertex_b)])
        self.assertEqual(by_bool.report.a_to_b.vertex_count, 2)
        self.assertTrue(np.isnan(by_bool.per_vertex_a[1]))
        as_bytes = roi.astype(np.uint8)
        with recorded("ssm_surface_distance") as calls:
            by_bytes = ssm.surface_distance(self.scene, bigger, roi_a=as_bytes)
        self.assertEqual(calls[0][2], address(as_bytes))
        # 256 and 0.5 are selected (a cast to uint8 would have made them 0).
        for other in (roi * 256, roi * 0.5, roi.tolist()):
            converted = ssm.surface_distance(self.scene, bigger, roi_a=other)
            self.assertEqual(converted.report.a_to_b.vertex_count, 2)
            np.testing.assert_array_equal(converted.per_vertex_a, by_bool.per_vertex_a)
        np.testing.assert_array_equal(by_bytes.per_vertex_a, by_bool.per_vertex_a)
        with self.assertRaises(ValueError) as caught:
            ssm.surface_distance(self.scene, bigger, roi_b=np.ones(7, bool))
        self.assertEqual(str(caught.exception), "roi_b: expected shape (8,), got (7,)")
        bigger.close()

    def test_wrong_shapes_and_ids_are_refused_by_name(self):
        cases = [
            (lambda: self.scene.closest_points(np.zeros((5, 2))),
             "points: expected shape (N, 3), got (5, 2)"),
            (lambda: self.scene.closest_points([1.0, 2.0, 3.0]),
             "points: expected shape (N, 3), got (3,)"),
            (lambda: self.scene.first_hits(np.zeros((5, 3)), np.ones((4, 3))),
             "directions: expected shape (5, 3), got (4, 3)"),
            (lambda: self.scene.all_hits([0, 0, 0, 1], [0, 0, 1]),
             "origin: expected shape (3,), got (4,)"),
            (lambda: ssm.Scene(self.context, self.vertices.ravel(), self.triangles),
             "vertices: expected shape (V, 3), got (24,)"),
            (lambda: ssm.Scene(self.context, self.vertices, self.triangles.astype(np.float32)),
             "triangles: expected integer ids, got float32 (convert with .astype(numpy.uint32) "
             "if the values are whole)"),
            (lambda: ssm.Scene(self.context, self.vertices, self.triangles.astype(np.int64) - 1),
             "triangles: ids must be in [0, 4294967295], got values in [-1, 6]"),
            (lambda: self.scene.closest_points([["a", "b", "c"]]),
             "points: expected numbers, got an array of <U1"),
        ]
        for call, message in cases:
            with self.assertRaises(ValueError, msg=message) as caught:
                call()
            self.assertEqual(str(caught.exception), message)
        with self.assertRaises(ValueError) as caught:  # rows of different lengths
            self.scene.closest_points([[1, 2, 3], [4, 5]])
        self.assertTrue(str(caught.exception).startswith("points: "), str(caught.exception))


class ModelArrays(unittest.TestCase):
    def setUp(self):
        self.context = ssm.Context(arena_bytes=1 << 20)
        self.model = ssm.Model(self.context, small_model())

    def tearDown(self):
        self.model.close()
        self.context.close()

    def test_model_arrays_are_views_of_the_librarys_own_pointers(self):
        info = self.model.info()
        library = lambda pointer: ctypes.cast(pointer, ctypes.c_void_p).value
        for view, pointer in ((self.model.mean(), info.mean), (self.model.modes(), info.modes),
                              (self.model.variances(), info.variances),
                              (self.model.triangles(), info.triangles)):
            self.assertEqual(address(view), library(pointer))
            self.assertFalse(view.flags.writeable)
        self.assertTrue(np.shares_memory(self.model.mean(), self.model.mean()))
        with self.assertRaises(ValueError):
            self.model.mean()[0, 0] = 1.0
        # Regions too: the ids the library points to.
        name, vertices, count = ctypes.c_char_p(), ctypes.POINTER(ctypes.c_uint32)(), \
            ctypes.c_size_t()
        ssm._check(ssm.lib.ssm_model_region(self.model.handle, 0, ctypes.byref(name),
                                            ctypes.byref(vertices), ctypes.byref(count)))
        self.assertEqual(address(self.model.regions()[name.value.decode()]), library(vertices))
        # The model's bytes are 64-byte aligned, as an mmap would be.
        self.assertEqual(address(self.model.mean()) % 64, 0)
        # The views stay valid after close(): they hold the Model's copy of the bytes.
        mean = self.model.mean()
        self.model.close()
        np.testing.assert_array_equal(mean, np.reshape(MEAN, (4, 3)))

    def test_instance_and_projection_pass_their_arrays_in_place(self):
        weights = np.array([2.0, -1.0], np.float32)
        with recorded("ssm_model_instance") as calls:
            shape = self.model.instance(weights)
        # model, weights, weight_count, transform, out_points, out_float_count
        self.assertEqual(calls[0][1:3], [address(weights), 2])
        self.assertEqual(calls[0][4:], [address(shape), 12])
        np.testing.assert_array_equal(self.model.instance([2, -1]), shape)  # ints converted
        np.testing.assert_array_equal(self.model.instance(weights.astype(np.float64)), shape)
        points = np.ascontiguousarray(shape[[0, 1]])
        ids = np.array([0, 1], np.uint32)
        with recorded("ssm_model_project") as calls:
            projected = self.model.project(points, ids=ids)
        # model, points, ids, count, options, out_weights, weight_count, out_projection
        self.assertEqual(calls[0][1:4], [address(points), address(ids), 2])
        self.assertEqual(calls[0][5:7], [address(projected.weights), 2])
        np.testing.assert_allclose(projected.weights, [2.0, -1.0], atol=1e-6)
        again = self.model.project(points.tolist(), ids=[0, 1])
        np.testing.assert_array_equal(again.weights, projected.weights)
        with self.assertRaises(ValueError) as caught:
            self.model.project(points, ids=[0])
        self.assertEqual(str(caught.exception), "ids: expected shape (2,), got (1,)")
        with self.assertRaises(ValueError) as caught:
            self.model.instance([[1.0, 2.0]])
        self.assertEqual(str(caught.exception), "weights: expected shape (k,), got (1, 2)")

    def test_similarity_takes_a_matrix_or_nine_numbers(self):
        turn = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
        by_matrix = ssm.Similarity.make(2.0, turn, np.array([1, 2, 3]))
        by_list = ssm.Similarity.make(2.0, (0, -1, 0, 1, 0, 0, 0, 0, 1), (1, 2, 3))
        self.assertEqual(list(by_matrix.rotation), list(by_list.rotation))
        np.testing.assert_array_equal(self.model.instance([2.0, -1.0], by_matrix)[1],
                                      [3.0, 22.0, 3.0])
        with self.assertRaises(ValueError) as caught:
            ssm.Similarity.make(1.0, np.eye(2))
        self.assertEqual(str(caught.exception),
                         "rotation: expected shape (3, 3) or (9,), got (2, 2)")

    def test_crc32c_reads_buffers_in_place(self):
        data = bytes(range(256)) * 4
        with recorded("ssm_crc32c") as calls:
            crc = ssm.crc32c(data)
        self.assertEqual(calls[0][0], address(np.frombuffer(data, np.uint8)))
        frame = np.frombuffer(data, np.float32)
        with recorded("ssm_crc32c") as calls:
            self.assertEqual(ssm.crc32c(frame), crc)
        self.assertEqual(calls[0][0:2], [address(frame), len(data)])
        self.assertEqual(ssm.crc32c(memoryview(data)[::2]), ssm.crc32c(data[::2]))
        self.assertEqual(ssm.crc32c(list(data[:9])), ssm.crc32c(data[:9]))


class FitArrays(unittest.TestCase):
    """The surface fit on test_fit_surface.py's synthetic head model and exact scan."""

    def setUp(self):
        self.fixture = test_fit_surface.FitSurfaceTest(
            "test_an_exact_scan_gives_back_the_shape_and_pose")
        self.fixture.setUp()
        _, _, posed = self.fixture.posed_truth()
        self.posed = posed.astype(np.float32)
        self.triangles = np.reshape(self.fixture.triangles, (-1, 3)).astype(np.uint32)
        self.options = ssm.fit_options_default()
        self.options.estimate_scale = 0

    def tearDown(self):
        self.fixture.tearDown()

    def test_fit_surface_reads_points_triangles_and_roi_in_place(self):
        model = self.fixture.model
        roi = np.ones(model.point_count, bool)
        with recorded("ssm_fit_surface") as calls:
            fit = model.fit_surface(self.posed, self.triangles, roi=roi, options=self.options)
        # model, points, point_count, triangles, triangle_count, roi, roi_count, options,
        # out_weights, weight_count, out_vertices, vertex_float_count, out_result
        call = calls[0]
        self.assertEqual(call[1:7], [address(self.posed), len(self.posed), address(self.triangles),
                                     len(self.triangles), address(roi), model.point_count])
        self.assertEqual(call[8:12], [address(fit.weights), 4, address(fit.vertices),
                                      3 * model.point_count])
        self.assertEqual(fit.result.converged, 1)
        # float64 points, int64 triangles and a 0/1 integer list give the same bits.
        converted = model.fit_surface(self.posed.astype(np.float64),
                                      self.triangles.astype(np.int64),
                                      roi=[1] * model.point_count, options=self.options)
        np.testing.assert_array_equal(converted.weights, fit.weights)
        np.testing.assert_array_equal(converted.vertices, fit.vertices)
        with self.assertRaises(ValueError) as caught:
            model.fit_surface(self.posed, self.triangles[:, :2])
        self.assertEqual(str(caught.exception),
                         f"triangles: expected shape (T, 3), got ({len(self.triangles)}, 2)")


if __name__ == "__main__":
    unittest.main()
