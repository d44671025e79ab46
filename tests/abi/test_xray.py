"""Python tests of the X-ray projection through the C ABI (ssm.Camera, Scene.*_image)."""
import math
import unittest

import numpy as np

import ssm


def octahedron(radius=1.0):
    """The regular octahedron |x| + |y| + |z| <= radius, outward counter-clockwise."""
    v = np.array([[radius, 0, 0], [-radius, 0, 0], [0, radius, 0], [0, -radius, 0],
                  [0, 0, radius], [0, 0, -radius]], np.float32)
    t = []
    for a, b in ((0, 2), (2, 1), (1, 3), (3, 0)):
        t.append([a, b, 4])
        t.append([b, a, 5])
    return v, np.array(t, np.uint32)


def parallel_like_camera(side=41, pixel=0.05):
    """Source 1000 units away along -z: nearly parallel rays, central ray through the origin
    landing on pixel ((side - 1) / 2, (side - 1) / 2) of the plane z = 1."""
    half = (side - 1) / 2 * pixel
    return ssm.camera_default(source=(0, 0, -1000), detector_origin=(-half, -half, 1),
                              pixel_size=(pixel, pixel), width=side, height=side)


class XrayImages(unittest.TestCase):
    def setUp(self):
        self.context = ssm.Context(arena_bytes=1 << 22, thread_count=2)
        self.scene = ssm.Scene(self.context, *octahedron())

    def tearDown(self):
        self.scene.close()
        self.context.close()

    def test_thickness_is_the_octahedron_chord(self):
        camera = parallel_like_camera()
        image, report = self.scene.thickness_image(camera)
        self.assertEqual(image.shape, (41, 41))
        self.assertEqual(report.unresolved, 0)
        # Along z through (x, y) the octahedron is 2 (1 - |x| - |y|) thick (rays tilt < 1e-3).
        for j in range(0, 41, 5):
            for i in range(0, 41, 5):
                x, y = (i - 20) * 0.05, (j - 20) * 0.05
                expected = max(0.0, 2 * (1 - abs(x) - abs(y)))
                self.assertAlmostEqual(float(image[j, i]), expected, delta=5e-3, msg=(i, j))
        mask, mask_report = self.scene.silhouette_image(camera)
        self.assertEqual(mask.dtype, np.uint8)
        self.assertTrue(np.array_equal(mask == 1, image > 0))
        self.assertEqual(mask_report.covered, int(np.count_nonzero(image > 0)))

    def test_project_and_calibrate(self):
        camera = ssm.camera_default(source=(5, -3, -600), detector_origin=(-100, -80, 400),
                                    pixel_size=(0.4, 0.4), width=500, height=400)
        rng = np.random.default_rng(1)
        points = rng.uniform(-60, 60, (10, 3))
        pixels, behind = ssm.project(self.context, camera, points)
        self.assertEqual(behind, 0)
        # The oracle: the intersection of the source->point line with the plane z = 400.
        for point, pixel in zip(points, pixels):
            s = (400 - camera.source[2]) / (point[2] - camera.source[2])
            hit = np.array(camera.source) + s * (point - np.array(camera.source))
            self.assertAlmostEqual(pixel[0], (hit[0] + 100) / 0.4, places=7)
            self.assertAlmostEqual(pixel[1], (hit[1] + 80) / 0.4, places=7)
        detector = ssm.camera_default(pixel_size=(0.4, 0.4), width=500, height=400)
        found, report = ssm.calibrate_camera(self.context, points, pixels, detector)
        self.assertLess(report.rms_pixels, 1e-7)
        for k in range(3):
            self.assertAlmostEqual(found.source[k], camera.source[k], delta=1e-6)
            self.assertAlmostEqual(found.detector_origin[k], camera.detector_origin[k], delta=1e-6)

    def test_bad_camera_is_named(self):
        camera = parallel_like_camera()
        camera.axis_v[1] = 0.5
        with self.assertRaises(ssm.SsmError) as caught:
            self.scene.thickness_image(camera)
        self.assertIn("axis_v", str(caught.exception))
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.calibrate_camera(self.context, np.zeros((3, 3)), np.zeros((3, 2)),
                                 ssm.camera_default(width=10, height=10))
        self.assertIn("at least 6 markers", str(caught.exception))
        with self.assertRaises(ValueError):
            ssm.camera_default(focal_length=3)


if __name__ == "__main__":
    unittest.main()


def brute_force_transform(features):
    """Squared distance to the nearest nonzero pixel by trying every one (inf without any)."""
    ys, xs = np.nonzero(features)
    height, width = features.shape
    if len(xs) == 0:
        return np.full((height, width), np.inf)
    gy, gx = np.mgrid[0:height, 0:width]
    d = (gx[..., None] - xs) ** 2 + (gy[..., None] - ys) ** 2
    return d.min(axis=2).astype(np.float64)


def brute_force_contour(mask):
    """Mask pixels with a 4-neighbour outside the mask (beyond the border counts as outside)."""
    inside = np.pad(mask != 0, 1)
    core = inside[1:-1, 1:-1]
    return core & ~(inside[:-2, 1:-1] & inside[2:, 1:-1] & inside[1:-1, :-2] & inside[1:-1, 2:])


class XrayDistances(unittest.TestCase):
    def setUp(self):
        self.context = ssm.Context(arena_bytes=1 << 20)

    def tearDown(self):
        self.context.close()

    def test_distance_transform_is_the_brute_force_one(self):
        rng = np.random.default_rng(4)
        for shape in ((1, 1), (9, 31), (30, 7), (24, 24)):
            features = rng.random(shape) < 0.05
            features[shape[0] // 2, shape[1] // 2] = True
            out = ssm.distance_transform(self.context, features)
            self.assertEqual(out.dtype, np.float32)
            np.testing.assert_array_equal(out.astype(np.float64), brute_force_transform(features))
        self.assertTrue(np.all(np.isinf(ssm.distance_transform(self.context,
                                                               np.zeros((5, 6), np.uint8)))))
        with self.assertRaises(ValueError):
            ssm.distance_transform(self.context, np.zeros(5, np.uint8))

    def test_contour_distance_is_the_brute_force_d(self):
        gy, gx = np.mgrid[0:40, 0:50]
        a = (gx - 20) ** 2 + (gy - 18) ** 2 <= 81
        b = (gx - 24) ** 2 + (gy - 20) ** 2 <= 100
        sa, sb = brute_force_contour(a), brute_force_contour(b)
        da, db = brute_force_transform(sa), brute_force_transform(sb)
        d = db[sa].sum() + da[sb].sum()
        result = ssm.contour_distance(self.context, a, b)
        self.assertEqual(result.report.d, d)
        self.assertEqual(result.report.contour_pixels_a, int(sa.sum()))
        self.assertEqual(result.report.contour_pixels_b, int(sb.sum()))
        self.assertAlmostEqual(result.report.rms_px, math.sqrt(d / (sa.sum() + sb.sum())), 12)
        self.assertAlmostEqual(result.report.hausdorff_px,
                               math.sqrt(max(db[sa].max(), da[sb].max())), 12)
        np.testing.assert_array_equal(result.distance_a.astype(np.float64), da)
        np.testing.assert_array_equal(result.distance_b.astype(np.float64), db)
        with self.assertRaises(ValueError):
            ssm.contour_distance(self.context, a, b[:-1])
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.contour_distance(self.context, np.zeros((1, 3000), np.uint8),
                                 np.zeros((1, 3000), np.uint8))
        self.assertIn("3000 x 1", str(caught.exception))
