"""Python tests of the ssm_model_* functions through abi/python/ssm.py.

The .ssm files are written here by an independent writer that follows docs/model-format.md, so
the tests also check that the document describes what the library reads."""
import ctypes
import math
import os
import struct
import unittest

import numpy as np

import ssm

HERE = os.path.dirname(os.path.abspath(__file__))
CORPUS = os.path.join(HERE, "..", "fuzz", "corpus", "model")
MAGIC = b"\x89SSM\r\n\x1a\n"


def write_ssm(mean, modes, variances, triangles=(), landmarks=(), regions=(), metadata=(),
              training_shapes=0, total_variance=None, version=1):
    """The bytes of an .ssm file, per docs/model-format.md. landmarks: (name, kind, element,
    (w0, w1, w2)); regions: (name, [ids]); metadata: (key, value)."""
    strings = bytearray()

    def add(text):
        encoded = text.encode()
        offset = len(strings)
        strings.extend(encoded + b"\0")
        return offset, len(encoded)

    landmark_bytes = b"".join(struct.pack("<4I3fI", *add(name), kind, element, *weights, 0)
                              for name, kind, element, weights in landmarks)
    region_bytes, region_vertices = b"", []
    for name, ids in regions:
        region_bytes += struct.pack("<4I", *add(name), len(region_vertices), len(ids))
        region_vertices += ids
    metadata_bytes = b"".join(struct.pack("<4I", *add(key), *add(value)) for key, value in metadata)
    sections = [
        (1, struct.pack(f"<{len(mean)}f", *mean)),
        (2, struct.pack(f"<{len(modes)}f", *modes)),
        (3, struct.pack(f"<{len(variances)}f", *variances)),
        (4, struct.pack(f"<{len(triangles)}I", *triangles)),
        (5, landmark_bytes),
        (6, region_bytes),
        (7, struct.pack(f"<{len(region_vertices)}I", *region_vertices)),
        (8, metadata_bytes),
        (9, bytes(strings)),
    ]
    align = lambda value: (value + 63) // 64 * 64
    cursor, directory, placed = 128 + 32 * len(sections), b"", []
    for kind, data in sections:
        offset = align(cursor)
        directory += struct.pack("<IIQQQ", kind, 0, offset, len(data), 0)
        placed.append((offset, data))
        cursor = offset + len(data)
    file_size = align(cursor)
    body = bytearray(file_size - 128)
    body[:len(directory)] = directory
    for offset, data in placed:
        body[offset - 128:offset - 128 + len(data)] = data
    if total_variance is None:
        total_variance = sum(variances)
    header = struct.pack("<8sIIQ8IdQQI", MAGIC, version, 128, file_size, len(mean) // 3,
                         len(variances), len(triangles) // 3, len(landmarks), len(regions),
                         len(metadata), len(sections), training_shapes, total_variance, 128,
                         file_size - 128, ssm.crc32c(bytes(body)))
    header += bytes(124 - len(header))
    header += struct.pack("<I", ssm.crc32c(header))
    return header + bytes(body)


def reseal(data):
    """Recomputes both checksums of an edited file."""
    data = bytearray(data)
    data[80:84] = struct.pack("<I", ssm.crc32c(bytes(data[128:])))
    data[124:128] = struct.pack("<I", ssm.crc32c(bytes(data[:124])))
    return bytes(data)


# A 4-point model whose modes are coordinate axes: every expected value is easy arithmetic.
MEAN = [0, 0, 0, 10, 0, 0, 0, 10, 0, 0, 0, 10]
MODE_X0 = [1] + [0] * 11         # moves x of point 0
MODE_Y1 = [0] * 4 + [1] + [0] * 7  # moves y of point 1
VARIANCES = [4.0, 1.0]


def small_model(**changes):
    arguments = dict(mean=MEAN, modes=MODE_X0 + MODE_Y1, variances=VARIANCES,
                     triangles=[0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2],
                     landmarks=[("tip", ssm.LANDMARK_VERTEX, 3, (1, 0, 0)),
                                ("centre", ssm.LANDMARK_SURFACE_POINT, 3, (0.2, 0.3, 0.5))],
                     regions=[("base", [0, 1, 2]), ("apex", [3])],
                     metadata=[("builder", "test_model.py"), ("inputs", "a\nb\nc\n"),
                               ("empty", "")],
                     training_shapes=3, total_variance=6.5)
    arguments.update(changes)
    return write_ssm(**arguments)


class ModelFile(unittest.TestCase):
    def setUp(self):
        self.context = ssm.Context(arena_bytes=1 << 20)

    def tearDown(self):
        self.context.close()

    def test_open_and_describe(self):
        data = small_model()
        self.assertEqual(len(data) % 64, 0)
        self.assertGreater(ssm.model_memory_required(data), 0)
        with ssm.Model(self.context, data) as model:
            info = model.info()
            self.assertEqual(info.format_version, ssm.MODEL_FORMAT_VERSION)
            self.assertEqual((info.point_count, info.mode_count, info.triangle_count),
                             (4, 2, 4))
            self.assertEqual((info.landmark_count, info.region_count, info.metadata_count),
                             (2, 2, 3))
            self.assertEqual(info.training_shape_count, 3)
            self.assertEqual(info.total_variance, 6.5)
            self.assertEqual((model.mean().shape, model.mean().dtype), ((4, 3), np.float32))
            np.testing.assert_array_equal(model.mean(), np.reshape(MEAN, (4, 3)))
            self.assertEqual(model.variances().shape, (2,))
            np.testing.assert_array_equal(model.variances(), VARIANCES)
            self.assertEqual(model.modes().shape, (2, 4, 3))
            np.testing.assert_array_equal(model.modes()[0], np.reshape(MODE_X0, (4, 3)))
            np.testing.assert_array_equal(model.modes()[1], np.reshape(MODE_Y1, (4, 3)))
            self.assertEqual(list(info.triangles[:12]), [0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2])
            self.assertEqual((model.triangles().shape, model.triangles().dtype),
                             ((4, 3), np.uint32))
            np.testing.assert_array_equal(model.triangles(),
                                          [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
            self.assertEqual(model.metadata(),
                             {"builder": "test_model.py", "inputs": "a\nb\nc\n", "empty": ""})
            landmarks = model.landmarks()
            self.assertEqual(landmarks[0], ("tip", ssm.LANDMARK_VERTEX, 3, (1.0, 0.0, 0.0)))
            self.assertEqual(landmarks[1][:3], ("centre", ssm.LANDMARK_SURFACE_POINT, 3))
            self.assertAlmostEqual(landmarks[1][3][2], 0.5)
            regions = model.regions()
            self.assertEqual(sorted(regions), ["apex", "base"])
            self.assertEqual(regions["base"].dtype, np.uint32)
            np.testing.assert_array_equal(regions["base"], [0, 1, 2])
            np.testing.assert_array_equal(regions["apex"], [3])
        self.assertEqual(self.context.memory_usage().arena_used, 0)

    def test_landmark_and_region_by_name(self):
        with ssm.Model(self.context, small_model()) as model:
            self.assertEqual(model.find_landmark("tip"), 0)
            self.assertEqual(model.find_landmark("centre"), 1)
            self.assertEqual(model.find_region("base"), 0)
            self.assertEqual(model.find_region("apex"), 1)
            with self.assertRaisesRegex(ssm.SsmError, 'no landmark named "nasion"'):
                model.find_landmark("nasion")
            with self.assertRaisesRegex(ssm.SsmError, 'no region named "tip"'):
                model.find_region("tip")
            # On an instance moved by the modes: the vertex landmark is point 3, the surface
            # point 0.2 p0 + 0.3 p2 + 0.5 p3 of triangle 3 = (1, 3, 2).
            points = model.instance([1.5, -2.0])
            np.testing.assert_array_equal(model.landmark_position("tip", points), points[3])
            w = np.float32([0.2, 0.3, 0.5]).astype(np.float64)  # the file stores float32
            p = points.astype(np.float64)
            expected = w[0] * p[1] + w[1] * p[3] + w[2] * p[2]
            np.testing.assert_allclose(model.landmark_position(1, points), expected, rtol=0,
                                       atol=1e-12)
            with self.assertRaisesRegex(ssm.SsmError, "vertex_float_count 9 is smaller than "
                                                      "3 x 4 points"):
                model.landmark_position(0, points[:3])
            broken = points.copy()
            broken[3, 1] = np.nan
            with self.assertRaisesRegex(ssm.SsmError, "vertex 3 of landmark 0 is not finite"):
                model.landmark_position(0, broken)
            with self.assertRaisesRegex(ssm.SsmError, "index 7, but the model has 2 landmarks"):
                model.landmark_position(7, points)

    def test_files_written_by_the_cpp_writer_open(self):
        names = sorted(n for n in os.listdir(CORPUS) if n.startswith("valid-"))
        self.assertTrue(names, "no seed files in " + CORPUS)
        for name in names:
            with open(os.path.join(CORPUS, name), "rb") as f:
                data = f.read()
            with ssm.Model(self.context, data) as model:
                self.assertEqual(model.metadata()["builder"], "model tests", name)

    def test_instance(self):
        with ssm.Model(self.context, small_model()) as model:
            mean = model.instance()
            self.assertEqual((mean.shape, mean.dtype), ((4, 3), np.float32))
            np.testing.assert_array_equal(mean, np.reshape(MEAN, (4, 3)))
            shape = model.instance([2.0, -1.0])
            self.assertEqual(shape[0, 0], 2.0)     # x of point 0
            self.assertEqual(shape[1, 1], -1.0)    # y of point 1
            self.assertEqual(shape[1, 0], 10.0)
            # Rotation by 90 degrees about z, scale 2, shift: point 1 (10, -1, 0) ->
            # 2 * (1, 10, 0) + (1, 2, 3).
            turn = ssm.Similarity.make(2.0, (0, -1, 0, 1, 0, 0, 0, 0, 1), (1, 2, 3))
            moved = model.instance([2.0, -1.0], turn)
            np.testing.assert_array_equal(moved[1], [3.0, 22.0, 3.0])
            np.testing.assert_array_equal(model.instance([5.0]),
                                          np.reshape([5.0] + MEAN[1:], (4, 3)))

    def test_projection(self):
        with ssm.Model(self.context, small_model()) as model:
            shape = model.instance([1.5, 0.5])
            weights, projection = model.project(shape)
            self.assertAlmostEqual(weights[0], 1.5, places=6)
            self.assertAlmostEqual(weights[1], 0.5, places=6)
            self.assertLess(projection.rms_residual, 1e-6)
            self.assertAlmostEqual(projection.mahalanobis, math.sqrt(1.5 ** 2 / 4 + 0.5 ** 2),
                                   places=6)
            expected_log = -0.5 * (1.5 ** 2 / 4 + 0.25 + math.log(2 * math.pi * 4)
                                   + math.log(2 * math.pi))
            self.assertAlmostEqual(projection.log_density, expected_log, places=6)
            # Only point 0 observed, at x = 3: mode 0 is determined, mode 1 only by the prior.
            # With sigma^2 = 4: b0 = 3 / (1 + 4 / 4) = 1.5, b1 = 0.
            weights, projection = model.project([[3.0, 0.0, 0.0]], ids=[0], noise_variance=4.0)
            self.assertAlmostEqual(weights[0], 1.5, places=6)
            self.assertAlmostEqual(weights[1], 0.0, places=6)
            # The same without the prior is underdetermined.
            with self.assertRaises(ssm.SsmError) as caught:
                model.project([[3.0, 0.0, 0.0]], ids=[0])
            self.assertEqual(caught.exception.status, ssm.ERROR_INVALID_ARGUMENT)
            self.assertIn("do not determine the 2 modes", caught.exception.message)

    def test_projection_with_pose(self):
        with ssm.Model(self.context, small_model()) as model:
            turn = ssm.Similarity.make(1.5, (0, 0, 1, 0, 1, 0, -1, 0, 0), (5, -5, 2))
            shape = model.instance([1.0, -0.5], turn)
            weights, projection = model.project(shape, pose=ssm.POSE_SIMILARITY)
            self.assertTrue(projection.converged)
            self.assertAlmostEqual(weights[0], 1.0, places=3)
            self.assertAlmostEqual(weights[1], -0.5, places=3)
            self.assertAlmostEqual(projection.transform.scale, 1.5, places=4)
            self.assertAlmostEqual(projection.transform.translation[0], 5.0, places=3)
            self.assertLess(projection.rms_residual, 1e-3)

    def test_corrupted_truncated_and_versioned_files(self):
        data = small_model()
        flipped = bytearray(data)
        flipped[len(data) // 2] ^= 0x01
        cases = [
            (bytes(flipped), ssm.ERROR_CHECKSUM, "payload checksum mismatch"),
            (data[:-64], ssm.ERROR_MALFORMED, "truncated"),
            (data[:100], ssm.ERROR_MALFORMED, "truncated"),
            (b"", ssm.ERROR_MALFORMED, "truncated: 0 bytes"),
            (b"solid ascii stl" + data[15:], ssm.ERROR_MALFORMED, "not an ssmkit model"),
            (small_model(version=2), ssm.ERROR_VERSION_MISMATCH, "format version 2"),
            (reseal(data[:24] + struct.pack("<I", 1 << 30) + data[28:]), ssm.ERROR_MALFORMED,
             "point_count is 1073741824"),
            (small_model(variances=[1.0, 4.0]), ssm.ERROR_MALFORMED, "not sorted"),
            (small_model(mean=MEAN[:-1] + [float("nan")]), ssm.ERROR_NON_FINITE, "MEAN[11]"),
            (small_model(training_shapes=2), ssm.ERROR_MALFORMED, "2 modes from 2 training"),
        ]
        for bad, status, fragment in cases:
            with self.assertRaises(ssm.SsmError, msg=fragment) as caught:
                ssm.Model(self.context, bad)
            self.assertEqual(caught.exception.status, status, caught.exception.message)
            self.assertIn("ssm_model_open", caught.exception.message)
            self.assertIn(fragment, caught.exception.message)
        self.assertEqual(self.context.memory_usage().arena_used, 0)

    def test_non_orthonormal_modes_are_refused(self):
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.Model(self.context, small_model(modes=MODE_X0 + MODE_X0))
        self.assertEqual(caught.exception.status, ssm.ERROR_MALFORMED)
        self.assertIn("not orthonormal", caught.exception.message)

    def test_arena_too_small(self):
        data = small_model()
        with ssm.Context(arena_bytes=ssm.model_memory_required(data) // 2) as small:
            with self.assertRaises(ssm.SsmError) as caught:
                ssm.Model(small, data)
            self.assertEqual(caught.exception.status, ssm.ERROR_OUT_OF_MEMORY)
            self.assertIn("ssm_model_memory_required", caught.exception.message)
        with ssm.Context(arena_bytes=ssm.model_memory_required(data)) as exact:
            ssm.Model(exact, data).close()

    def test_null_and_bad_arguments(self):
        L = ssm.lib
        data = small_model()
        handle = ctypes.c_void_p()
        self.assertEqual(L.ssm_model_open(None, data, len(data), ctypes.byref(handle)),
                         ssm.ERROR_NULL_ARGUMENT)
        self.assertIn("context is NULL", ssm.last_error())
        self.assertEqual(L.ssm_model_open(self.context.handle, None, 10, ctypes.byref(handle)),
                         ssm.ERROR_NULL_ARGUMENT)
        self.assertEqual(L.ssm_model_memory_required(data, len(data), None),
                         ssm.ERROR_NULL_ARGUMENT)
        self.assertEqual(L.ssm_model_close(None), ssm.ERROR_NULL_ARGUMENT)
        self.assertEqual(L.ssm_model_info(None, None), ssm.ERROR_NULL_ARGUMENT)
        self.assertEqual(L.ssm_model_project_options_default(None), ssm.ERROR_NULL_ARGUMENT)
        model = ssm.Model(self.context, data)
        out = (ctypes.c_float * 12)()
        weights = (ctypes.c_float * 2)()
        self.assertEqual(L.ssm_model_instance(model.handle, None, 1, None, out, 12),
                         ssm.ERROR_NULL_ARGUMENT)
        self.assertEqual(L.ssm_model_instance(model.handle, None, 0, None, out, 11),
                         ssm.ERROR_BUFFER_TOO_SMALL)
        self.assertIn("the output holds 11 floats", self.context.last_error())
        nan = ssm.c_pointer(np.array([float("nan")], np.float32))
        self.assertEqual(L.ssm_model_instance(model.handle, nan, 1, None, out, 12),
                         ssm.ERROR_NON_FINITE)
        too_many = ssm.c_pointer(np.zeros(3, np.float32))
        self.assertEqual(L.ssm_model_instance(model.handle, too_many, 3, None, out, 12),
                         ssm.ERROR_INVALID_ARGUMENT)
        mirror = ssm.Similarity.make(1.0, (-1, 0, 0, 0, 1, 0, 0, 0, 1))
        self.assertEqual(L.ssm_model_instance(model.handle, None, 0, ctypes.byref(mirror), out,
                                              12), ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("transform: rotation has determinant", self.context.last_error())
        self.assertEqual(L.ssm_model_project(model.handle, None, None, 4, None, weights, 2, None),
                         ssm.ERROR_NULL_ARGUMENT)
        self.assertEqual(L.ssm_model_project(model.handle, out, None, 3, None, weights, 2, None),
                         ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("point_count is 3, not the model's 4", self.context.last_error())
        self.assertEqual(L.ssm_model_project(model.handle, out, None, 4, None, weights, 1, None),
                         ssm.ERROR_BUFFER_TOO_SMALL)
        ids = (ctypes.c_uint32 * 2)(1, 1)
        self.assertEqual(L.ssm_model_project(model.handle, out, ids, 2, None, weights, 2, None),
                         ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("point id 1 appears twice", self.context.last_error())
        options = ssm.model_project_options_default()
        options.pose = 7
        self.assertEqual(L.ssm_model_project(model.handle, out, None, 4, ctypes.byref(options),
                                             weights, 2, None), ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("pose 7", self.context.last_error())
        key, value = ctypes.c_char_p(), ctypes.c_char_p()
        self.assertEqual(L.ssm_model_metadata(model.handle, 3, ctypes.byref(key),
                                              ctypes.byref(value)), ssm.ERROR_NOT_FOUND)
        landmark = ssm.Landmark(struct_size=4)
        self.assertEqual(L.ssm_model_landmark(model.handle, 0, ctypes.byref(landmark)),
                         ssm.ERROR_VERSION_MISMATCH)
        self.assertEqual(L.ssm_model_region(model.handle, 0, None, None, None),
                         ssm.ERROR_NULL_ARGUMENT)
        handle_value = model.handle
        model.close()
        self.assertEqual(L.ssm_model_close(handle_value), ssm.ERROR_INVALID_HANDLE)
        self.assertIn("model was closed", ssm.last_error())


if __name__ == "__main__":
    unittest.main()
