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
