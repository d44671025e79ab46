"""Python test of ssm_template_from_measurements through abi/python/ssm.py: a synthetic
head-like model (an ellipsoid sampled on a latitude-longitude grid, three stretch modes, the
four cranial landmarks) written by the independent .ssm writer of test_model.py; the template
for measurements of a known shape must reproduce them, measured here in Python."""
import math
import unittest

import numpy as np

import ssm
from test_model import write_ssm

AXES = (72.0, 60.0, 58.0)  # forward (x), lateral (y), up (z), mm; synthetic


def ellipsoid_grid(rings=24, segments=48):
    points = [(0.0, 0.0, 1.0)]
    for i in range(1, rings):
        theta = math.pi * i / rings
        for j in range(segments):
            phi = 2 * math.pi * j / segments
            points.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                           math.cos(theta)))
    points.append((0.0, 0.0, -1.0))
    return points


def nearest(points, target):
    return min(range(len(points)), key=lambda i: sum((a - b) ** 2 for a, b in zip(points[i], target)))


def measure(points, ids):
    """Porion width, nasion-occiput and vertex height by their definitions over every vertex
    of the (n, 3) `points` (in double precision)."""
    points = np.asarray(points, dtype=np.float64)
    left, right, nasion, occiput = (points[ids[name]] for name in
                                    ("porion_left", "porion_right", "nasion", "occiput"))
    origin = (left + right) / 2
    e, f = left - right, nasion - origin
    n = np.cross(e, f)
    up = n / np.linalg.norm(n)
    heights = (points - origin) @ up
    height = heights.max() if heights.max() >= -heights.min() else -heights.min()
    return np.linalg.norm(e), np.linalg.norm(nasion - occiput), height


class TemplateTest(unittest.TestCase):
    def setUp(self):
        unit = ellipsoid_grid()
        mean = []
        for x, y, z in unit:
            mean += [AXES[0] * x, AXES[1] * y, AXES[2] * z + 12]
        m = len(unit)
        modes = []
        for axis in range(3):  # stretches along x, y, z: orthogonal by construction
            field = [0.0] * (3 * m)
            for v, point in enumerate(unit):
                field[3 * v + axis] = point[axis]
            length = math.sqrt(sum(value * value for value in field))
            modes += [value / length for value in field]
        self.ids = {
            "porion_left": nearest(unit, (-0.07, 1, -0.2)),
            "porion_right": nearest(unit, (-0.07, -1, -0.2)),
            "nasion": nearest(unit, (1, 0, -0.1)),
            "occiput": nearest(unit, (-1, 0, 0)),
        }
        landmarks = [(name, 0, vertex, (1.0, 0.0, 0.0)) for name, vertex in self.ids.items()]
        self.variances = [120.0 ** 2, 100.0 ** 2, 90.0 ** 2]
        self.mean, self.modes, self.m = mean, modes, m
        data = write_ssm(mean, modes, self.variances, landmarks=landmarks, training_shapes=30)
        self.context = ssm.Context(arena_bytes=1 << 22)
        self.model = ssm.Model(self.context, data)

    def tearDown(self):
        self.model.close()
        self.context.close()

    def test_template_reproduces_the_measurements_of_a_known_shape(self):
        b = (80.0, -60.0, 40.0)
        truth = [self.mean[r] + sum(b[k] * self.modes[k * 3 * self.m + r] for k in range(3))
                 for r in range(3 * self.m)]
        bone = measure(np.reshape(truth, (-1, 3)), self.ids)
        skin = (bone[0] + 6, bone[1] + 6, bone[2] + 3)  # default 3 mm at each contact point
        weights, vertices, sd, result = self.model.template_from_measurements(*skin)
        self.assertEqual((weights.shape, weights.dtype), ((3,), np.float32))
        self.assertEqual((vertices.shape, vertices.dtype), ((self.m, 3), np.float32))
        self.assertEqual((sd.shape, sd.dtype), ((self.m,), np.float32))
        self.assertEqual(result.converged, 1)
        fitted = measure(vertices, self.ids)
        for i in range(3):
            self.assertAlmostEqual(result.bone_mm[i], bone[i], places=9)
            self.assertAlmostEqual(fitted[i], bone[i], delta=0.05)
            self.assertAlmostEqual(result.fitted_mm[i], fitted[i], delta=1e-3)
        self.assertTrue(np.all(np.isfinite(sd) & (sd >= 0)))
        self.assertLess(result.mahalanobis, 3)

    def test_options_change_the_soft_tissue(self):
        options = ssm.template_options_default()
        for c in range(ssm.CONTACT_COUNT):
            options.soft_tissue_mm[c] = 0.0
        _, _, _, result = self.model.template_from_measurements(120, 145, 70, options)
        self.assertEqual(list(result.bone_mm), [120, 145, 70])

    def test_bad_measurements_are_refused_by_name(self):
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.template_from_measurements(float("nan"), 145, 70)
        self.assertEqual(caught.exception.name, "SSM_ERROR_NON_FINITE")
        self.assertIn("porion_width", caught.exception.message)
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.template_from_measurements(120, 145, 500)
        self.assertEqual(caught.exception.name, "SSM_ERROR_IMPLAUSIBLE")
        self.assertIn("vertex_height", caught.exception.message)
        self.assertIn("57..168", caught.exception.message)

    def test_bad_options_are_refused_by_name(self):
        # A NaN tolerance used to run out of iterations (NOT_CONVERGED); estimate_scale 7 was
        # taken as "yes".
        for field, value in (("tolerance", float("nan")), ("estimate_scale", 7),
                             ("measurement_sd_mm", float("inf")), ("max_mahalanobis", float("nan"))):
            options = ssm.template_options_default()
            setattr(options, field, value)
            with self.assertRaises(ssm.SsmError) as caught:
                self.model.template_from_measurements(120, 145, 70, options)
            self.assertEqual(caught.exception.name, "SSM_ERROR_INVALID_ARGUMENT", field)
            self.assertIn(field, caught.exception.message)


def registry(points, ids):
    """Every registry measurement by its definition on a model instance (include/ssm/ssm.h),
    over every vertex of the (n, 3) `points`, and the convex hull perimeter of the outline (an
    independent oracle of the tape's support-function integral)."""
    points = np.asarray(points, dtype=np.float64)
    left, right, nasion, occiput = (points[ids[name]] for name in
                                    ("porion_left", "porion_right", "nasion", "occiput"))
    origin = (left + right) / 2
    lateral = (left - right) / np.linalg.norm(left - right)
    up = np.cross(left - right, nasion - origin)
    up /= np.linalg.norm(up)
    q = points - origin
    sign = -1.0 if (q @ up).max() < -(q @ up).min() else 1.0
    up, forward = sign * up, np.cross(up, lateral)  # forward towards the nasion
    lateral = np.cross(forward, up)                 # right-handed
    x, y, z = q @ lateral, q @ forward, q @ up
    theta = 2 * np.pi * np.arange(64) / 64
    support = (np.outer(np.cos(theta), y) + np.outer(np.sin(theta), x)).max(axis=1)
    values = {
        "porion_width": np.linalg.norm(left - right),
        "nasion_occiput": np.linalg.norm(nasion - occiput),
        "vertex_height": z.max(),
        "head_breadth": x.max() - x.min(),
        "head_length": y.max() - y.min(),
        "head_circumference": support.sum() * 2 * np.pi / 64,
    }
    return values, hull_perimeter(np.column_stack([x, y])), (origin, lateral, forward, up)


def hull_perimeter(points):
    """Perimeter of the convex hull of 2-D points (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 9))))

    def half(sequence):
        chain = []
        for p in sequence:
            while len(chain) >= 2 and ((chain[-1][0] - chain[-2][0]) * (p[1] - chain[-2][1]) -
                                       (chain[-1][1] - chain[-2][1]) * (p[0] - chain[-2][0])) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    hull = half(pts)[:-1] + half(reversed(pts))[:-1]
    return sum(math.dist(hull[i], hull[(i + 1) % len(hull)]) for i in range(len(hull)))


class TemplateSetTest(unittest.TestCase):
    setUp = TemplateTest.setUp
    tearDown = TemplateTest.tearDown

    def test_registry_lists_every_measurement(self):
        infos = ssm.measurements()
        self.assertEqual([i.name.decode() for i in infos],
                         ["porion_width", "nasion_occiput", "vertex_height", "head_breadth",
                          "head_length", "head_circumference"])
        for info in infos:
            self.assertEqual(ssm.measurement_find(info.name.decode()), info.id)
            self.assertGreater(info.reading_sd_mm, 0)
        tape = ssm.measurement_describe(ssm.measurement_find("head_circumference"))
        self.assertEqual(tape.instrument, ssm.INSTRUMENT_TAPE)
        self.assertEqual(tape.instrument_name, b"tape")
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.measurement_find("head_girth")
        self.assertEqual(caught.exception.name, "SSM_ERROR_NOT_FOUND")

    def test_template_from_circumference_length_and_breadth(self):
        b = (80.0, -60.0, 40.0)
        truth = [self.mean[r] + sum(b[k] * self.modes[k * 3 * self.m + r] for k in range(3))
                 for r in range(3 * self.m)]
        bone, _, _ = registry(np.reshape(truth, (-1, 3)), self.ids)
        readings = {"head_circumference": bone["head_circumference"] + 2 * math.pi * 3,
                    "head_length": bone["head_length"] + 6,
                    "head_breadth": (bone["head_breadth"] + 6, 0.3)}
        weights, vertices, sd, result = self.model.template_from_measurement_set(readings)
        self.assertEqual(result.converged, 1)
        self.assertEqual(result.count, 3)
        fitted, hull, frame = registry(vertices, self.ids)
        for i, name in enumerate(readings):
            self.assertAlmostEqual(result.bone_mm[i], bone[name], places=9)
            self.assertAlmostEqual(fitted[name], bone[name], delta=0.05, msg=name)
            self.assertAlmostEqual(result.fitted_mm[i], fitted[name], delta=1e-3, msg=name)
        self.assertAlmostEqual(result.sd_mm[2], 0.3)
        self.assertAlmostEqual(result.sd_mm[0], 1.0)
        for name, value in fitted.items():
            self.assertAlmostEqual(result.template_mm[ssm.measurement_find(name)], value,
                                   delta=1e-3, msg=name)
        self.assertAlmostEqual(result.cephalic_index,
                               100 * fitted["head_breadth"] / fitted["head_length"], delta=1e-3)
        # The support-function integral against the exact hull perimeter of the outline.
        self.assertAlmostEqual(fitted["head_circumference"], hull, delta=0.5)
        # The head frame and landmarks, and the template written in it.
        origin, lateral, forward, up = frame
        returned = np.reshape(list(result.head_frame), (4, 3))
        for got, want in zip(returned, frame):
            np.testing.assert_allclose(got, want, atol=1e-4)
        options = ssm.template_set_options_default()
        options.head_frame = 1
        _, in_head, _, _ = self.model.template_from_measurement_set(readings, options)
        left = in_head[self.ids["porion_left"]]
        np.testing.assert_allclose(np.abs(left), [fitted["porion_width"] / 2, 0, 0], atol=1e-3)
        nasion = in_head[self.ids["nasion"]]
        self.assertAlmostEqual(float(nasion[0]), 0, delta=1e-3)
        self.assertAlmostEqual(float(nasion[2]), 0, delta=1e-3)
        self.assertGreater(float(nasion[1]), 0)

    def test_bad_readings_are_refused_by_name(self):
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.template_from_measurement_set({"head_length": 150})
        self.assertEqual(caught.exception.name, "SSM_ERROR_INVALID_ARGUMENT")
        self.assertIn("value_count", caught.exception.message)
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.template_from_measurement_set({"head_length": 150,
                                                      "head_circumference": 900})
        self.assertEqual(caught.exception.name, "SSM_ERROR_IMPLAUSIBLE")
        self.assertIn("head_circumference", caught.exception.message)


class TemplateWithoutLandmarksTest(unittest.TestCase):
    def test_a_model_without_the_landmarks_says_which_is_missing(self):
        data = write_ssm([0, 0, 0, 10, 0, 0, 0, 10, 0, 0, 0, 10],
                         [1] + [0] * 11, [4.0], training_shapes=3)
        with ssm.Context(arena_bytes=1 << 20) as context:
            model = ssm.Model(context, data)
            with self.assertRaises(ssm.SsmError) as caught:
                model.template_from_measurements(120, 145, 70)
            self.assertEqual(caught.exception.name, "SSM_ERROR_NOT_FOUND")
            self.assertIn("porion_left", caught.exception.message)
            model.close()


if __name__ == "__main__":
    unittest.main()
