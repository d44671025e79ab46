"""Python test of ssm_fit_surface through abi/python/ssm.py: a synthetic head-like model (an
ellipsoid on a latitude-longitude grid with triangles, three stretch modes and one bulge mode),
written by the independent .ssm writer of test_model.py; a synthetic scan of a known, posed
instance - points sampled on its triangles, exact and with noise - must give back the shape."""
import math
import random
import unittest

import numpy as np

import ssm
from test_model import write_ssm

AXES = (72.0, 60.0, 58.0)  # forward (x), lateral (y), up (z), mm; synthetic


def ellipsoid_mesh(rings=20, segments=40):
    points = [(0.0, 0.0, 1.0)]
    for i in range(1, rings):
        theta = math.pi * i / rings
        for j in range(segments):
            phi = 2 * math.pi * j / segments
            points.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                           math.cos(theta)))
    points.append((0.0, 0.0, -1.0))
    ring = lambda i, j: 1 + (i - 1) * segments + j % segments
    south = len(points) - 1
    triangles = []
    for j in range(segments):
        triangles += [0, ring(1, j), ring(1, j + 1)]
        triangles += [south, ring(rings - 1, j + 1), ring(rings - 1, j)]
    for i in range(1, rings - 1):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            triangles += [a, c, b, b, c, d]
    return points, triangles


def rotation(axis, angle):
    x, y, z = (a / math.sqrt(sum(b * b for b in axis)) for a in axis)
    c, s, t = math.cos(angle), math.sin(angle), 1 - math.cos(angle)
    return [t * x * x + c, t * x * y - s * z, t * x * z + s * y,
            t * x * y + s * z, t * y * y + c, t * y * z - s * x,
            t * x * z - s * y, t * y * z + s * x, t * z * z + c]


class FitSurfaceTest(unittest.TestCase):
    def setUp(self):
        unit, self.triangles = ellipsoid_mesh()
        m = len(unit)
        mean = []
        for x, y, z in unit:
            mean += [AXES[0] * x, AXES[1] * y, AXES[2] * z + 12]
        fields = []
        for axis in range(3):  # stretches along x, y, z
            field = [0.0] * (3 * m)
            for v, point in enumerate(unit):
                field[3 * v + axis] = point[axis]
            fields.append(field)
        # A frontal bulge along the radius, made orthogonal to the stretches (Gram-Schmidt).
        bulge = []
        for x, y, z in unit:
            w = math.exp(-3 * (1 - x))
            bulge += [w * x, w * y, w * z]
        fields.append(bulge)
        modes = []
        for field in fields:
            for previous in modes:
                dot = sum(a * b for a, b in zip(field, previous))
                field = [a - dot * b for a, b in zip(field, previous)]
            length = math.sqrt(sum(a * a for a in field))
            modes.append([a / length for a in field])
        self.m, self.mean, self.modes = m, mean, modes
        self.variances = [120.0 ** 2, 100.0 ** 2, 90.0 ** 2, 40.0 ** 2]
        data = write_ssm(mean, [a for mode in modes for a in mode], self.variances,
                         triangles=self.triangles, training_shapes=30)
        # Room for this model and a second, small-capacity one (test_bad_scans...).
        self.context = ssm.Context(arena_bytes=ssm.model_memory_required(data, 20000, 20000) +
                                   ssm.model_memory_required(data, 100, 100))
        self.model = ssm.Model(self.context, data, max_fit_points=20000, max_fit_triangles=20000)
        self.data = data

    def tearDown(self):
        self.model.close()
        self.context.close()

    def posed_truth(self, scale=1.0):
        b = [70.0, -50.0, 30.0, 25.0]
        shape = [self.mean[r] + sum(b[k] * self.modes[k][r] for k in range(4))
                 for r in range(3 * self.m)]
        r, t, s = rotation((0.2, 1.0, 0.3), 0.3), (15.0, -20.0, 5.0), scale
        posed = []
        for v in range(self.m):
            p = shape[3 * v:3 * v + 3]
            posed.append([s * sum(r[3 * i + j] * p[j] for j in range(3)) + t[i] for i in range(3)])
        return b, (s, r, t), np.array(posed)

    def scan(self, posed, count, noise, seed):
        """(count, 3) points uniformly on the posed instance's triangles, plus Gaussian noise."""
        rng = random.Random(seed)
        points = []
        triangle_count = len(self.triangles) // 3
        for _ in range(count):
            a, b, c = self.triangles[3 * rng.randrange(triangle_count):][:3]
            u, w = rng.random(), rng.random()
            if u + w > 1:
                u, w = 1 - u, 1 - w
            points.append([(1 - u - w) * posed[a, i] + u * posed[b, i] + w * posed[c, i] +
                           rng.gauss(0, noise) for i in range(3)])
        return np.array(points)

    def test_an_exact_scan_gives_back_the_shape_and_pose(self):
        b, (s, r, t), posed = self.posed_truth()
        options = ssm.fit_options_default()
        options.noise_sd_mm = 1e-3
        options.tolerance = 1e-12
        # Rigid: the three stretch modes span a uniform scaling, so a scale would not be unique.
        options.estimate_scale = 0
        # The instance as a mesh, and as a cloud of its vertices.
        for triangles in (np.reshape(self.triangles, (-1, 3)), None):
            weights, vertices, result = self.model.fit_surface(posed, triangles, options=options)
            self.assertEqual(result.converged, 1)
            for k in range(4):
                self.assertAlmostEqual(weights[k], b[k], delta=1e-3 * math.sqrt(self.variances[k]))
            self.assertAlmostEqual(result.transform.scale, s, delta=1e-4)
            for i in range(3):
                self.assertAlmostEqual(result.transform.translation[i], t[i], delta=1e-2)
            self.assertEqual(vertices.shape, (self.m, 3))
            self.assertLess(np.max(np.abs(vertices - posed)), 1e-3)

    def test_a_noisy_scan_cloud_is_fitted_within_the_noise(self):
        b, _, posed = self.posed_truth(scale=1.05)
        cloud = self.scan(posed, 6000, 0.3, seed=5)
        weights, vertices, result = self.model.fit_surface(cloud)
        self.assertEqual(result.converged, 1)
        errors = np.linalg.norm(vertices - posed, axis=1)
        self.assertLess(sum(errors) / self.m, 0.3)
        self.assertEqual(result.target_to_model.sample_count, 6000)
        self.assertLess(result.target_to_model.mean, 0.35)

    def test_the_plausibility_fields_come_back(self):
        options = ssm.fit_options_default()
        self.assertEqual(options.noise_sd_mm, 0.0)  # the model's own noise
        self.assertEqual(options.max_mahalanobis, 0.0)  # the model's default bound
        self.assertEqual(options.mahalanobis_policy, ssm.FIT_REFUSE)
        self.assertEqual(options.skin, 0)
        _, _, posed = self.posed_truth()
        _, _, result = self.model.fit_surface(posed, options=options)
        self.assertEqual(result.verdict, ssm.FIT_PLAUSIBLE)
        self.assertGreater(result.noise_sd_mm, 0.0)
        self.assertGreaterEqual(result.max_mahalanobis, 5.0)
        self.assertLessEqual(result.mahalanobis, result.max_mahalanobis)
        options.mahalanobis_policy = 5
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface(posed, options=options)
        self.assertIn("mahalanobis_policy", caught.exception.message)

    def test_bad_scans_are_refused_by_name(self):
        _, _, posed = self.posed_truth()
        broken = posed.copy()
        broken[2, 1] = float("nan")
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface(broken)
        self.assertEqual(caught.exception.name, "SSM_ERROR_NON_FINITE")
        self.assertIn("point 2", caught.exception.message)
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface(posed, roi=[1] * (self.m - 1))
        self.assertEqual(caught.exception.name, "SSM_ERROR_INVALID_ARGUMENT")
        self.assertIn("roi_count", caught.exception.message)
        small = ssm.Model(self.context, self.data, max_fit_points=100, max_fit_triangles=100)
        with self.assertRaises(ssm.SsmError) as caught:
            small.fit_surface(posed)
        self.assertEqual(caught.exception.name, "SSM_ERROR_BUFFER_TOO_SMALL")
        self.assertIn("opened for at most 100", caught.exception.message)
        small.close()

    def test_degenerate_scans_and_implausible_fits_are_refused(self):
        # 3,000 copies of one point used to be "fitted" at scale 0.
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface([[1.0, 2.0, 3.0]] * 3000)
        self.assertEqual(caught.exception.name, "SSM_ERROR_INVALID_ARGUMENT")
        self.assertIn("3000 points, 1 distinct", caught.exception.message)
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface([[1.0, 2.0, 3.0]])
        self.assertIn("1 point, 1 distinct", caught.exception.message)
        line = [(0.5 * i, 0.25 * i, 7.0) for i in range(200)]
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface(line)
        self.assertIn("lie on a line", caught.exception.message)
        _, _, posed = self.posed_truth()
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface(posed * 1e12)
        self.assertEqual(caught.exception.name, "SSM_ERROR_INVALID_ARGUMENT")
        self.assertIn("outside the range the fit computes in", caught.exception.message)
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface(posed * 0.01)
        self.assertEqual(caught.exception.name, "SSM_ERROR_IMPLAUSIBLE")
        self.assertIn("plausible band [0.5, 2]", caught.exception.message)
        options = ssm.fit_options_default()
        options.estimate_scale = 7
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.fit_surface(posed, options=options)
        self.assertEqual(caught.exception.name, "SSM_ERROR_INVALID_ARGUMENT")
        self.assertIn("estimate_scale is 7 (must be 0 or 1)", caught.exception.message)


if __name__ == "__main__":
    unittest.main()
