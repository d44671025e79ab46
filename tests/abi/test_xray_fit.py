"""Python tests of shape from X-ray projections, DRRs and Canny edges through the C ABI
(Model.xray_fit, ssm.volume_drr, ssm.canny_edges)."""
import math
import os
import unittest

import numpy as np

import ssm

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
MODEL = os.path.join(ROOT, "data", "models", "infant-neurocranium.ssm")


def view_camera(centre, axis, pixels, extent):
    """A view along model axis `axis` (0 x, 1 y) through `centre`: source 600 mm before it,
    detector 400 mm behind it, covering 1.5 x `extent` magnified 1000 / 600."""
    direction = np.zeros(3)
    direction[axis] = 1.0
    axis_u = np.zeros(3)
    axis_u[1 - axis] = 1.0  # the other horizontal axis
    axis_v = np.array([0.0, 0.0, -1.0])  # rows run down
    pixel = 1.5 * extent * 1000 / 600 / pixels
    half = (pixels - 1) / 2 * pixel
    origin = centre + 400 * direction - half * axis_u - half * axis_v
    return ssm.camera_default(source=centre - 600 * direction, detector_origin=origin,
                              axis_u=axis_u, axis_v=axis_v, pixel_size=(pixel, pixel),
                              width=pixels, height=pixels)


class XrayFit(unittest.TestCase):
    def setUp(self):
        with open(MODEL, "rb") as f:
            data = f.read()
        self.context = ssm.Context(arena_bytes=64 << 20, thread_count=1)
        self.model = ssm.Model(self.context, data)
        mean = self.model.mean()
        low, high = mean.min(axis=0), mean.max(axis=0)
        self.centre = 0.5 * (low + high)
        self.extent = float((high - low).max())

    def tearDown(self):
        self.model.close()
        self.context.close()

    def silhouettes(self, weights, cameras):
        points = self.model.instance(weights)
        scene = ssm.Scene(self.context, points, self.model.triangles())
        try:
            return [scene.silhouette_image(camera).image for camera in cameras]
        finally:
            scene.close()

    def test_two_views_recover_the_shape_and_thickness_equals_silhouette(self):
        sds = np.array([1.2, -1.0, 0.8])
        truth = (sds * np.sqrt(self.model.variances()[:3])).astype(np.float32)
        cameras = [view_camera(self.centre, 1, 64, self.extent),
                   view_camera(self.centre, 0, 64, self.extent)]
        masks = self.silhouettes(truth, cameras)
        options = ssm.xray_fit_options_default(modes=3, levels=3)
        fit = self.model.xray_fit(cameras, masks, options=options)
        self.assertEqual(fit.weights.shape, (3,))
        self.assertEqual(fit.vertices.shape, (self.model.info().point_count, 3))
        self.assertEqual(fit.result.view_count, 2)
        self.assertLess(fit.result.end_rms_px, fit.result.start_rms_px)
        self.assertLess(fit.result.end_rms_px, 1.0)
        # The vertices are the fitted instance; the error to the truth below half the mean's.
        np.testing.assert_array_equal(fit.vertices, self.model.instance(fit.weights))
        truth_points = self.model.instance(truth)
        mean_error = math.sqrt(((self.model.mean() - truth_points) ** 2).sum(axis=1).mean())
        fit_error = math.sqrt(((fit.vertices - truth_points) ** 2).sum(axis=1).mean())
        self.assertLess(fit_error, 0.5 * mean_error)
        # A thickness image (> 0 inside) is the same target as its silhouette.
        thickness = [m.astype(np.float32) * 7.5 for m in masks]
        same = self.model.xray_fit(cameras, thickness, kinds=ssm.XRAY_THICKNESS, options=options)
        np.testing.assert_array_equal(same.weights, fit.weights)
        self.assertEqual(same.result.contour_distance_px2, fit.result.contour_distance_px2)

    def test_bad_input_is_refused_by_name(self):
        camera = view_camera(self.centre, 1, 32, self.extent)
        empty = np.zeros((32, 32), np.uint8)
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.xray_fit(camera, empty, options=ssm.xray_fit_options_default(modes=2))
        self.assertIn("view 0 is empty", str(caught.exception))
        with self.assertRaises(ValueError):
            self.model.xray_fit(camera, np.zeros((31, 32), np.uint8))
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.xray_fit(camera, empty + 1,
                                options=ssm.xray_fit_options_default(modes=0))
        self.assertIn("0 only with the pose or the intrinsics", str(caught.exception))


class DrrAndCanny(unittest.TestCase):
    def setUp(self):
        self.context = ssm.Context(arena_bytes=1 << 20, thread_count=1)

    def tearDown(self):
        self.context.close()

    def test_drr_of_a_box_and_the_canny_region_of_its_image(self):
        values = np.zeros((12, 16, 20), np.float32)  # z, y, x
        values[2:10, 3:13, 4:16] = 0.05
        half = 15.5 * 1.0  # 1 mm pixels at z = 500, 0.5 mm at the box: it spans 16 mm
        camera = ssm.camera_default(source=(9.5, 7.5, -500),
                                    detector_origin=(9.5 - half, 7.5 - half, 500),
                                    pixel_size=(1.0, 1.0), width=32, height=32)
        image, report = ssm.volume_drr(self.context, values, camera)
        self.assertGreater(report.covered, 0)
        # Pixel (16, 16): 0.25 voxel off the central ray, through 8 voxels of mu 0.05 along z.
        self.assertAlmostEqual(float(image[16, 16]), 0.4, delta=2e-3)
        self.assertEqual(float(image[0, 0]), 0.0)
        bright = ssm.volume_drr(self.context, values, camera,
                                options=ssm.drr_options_default(i0=1000.0)).image
        np.testing.assert_allclose(bright, 1000 * np.exp(-image.astype(np.float64)), rtol=1e-5)
        # Canny edges of the DRR: a closed outline whose region is inside the box's shadow.
        edges, region = ssm.canny_edges(self.context, image)
        self.assertGreater(int(edges.sum()), 0)
        self.assertGreater(int(region.sum()), 0)
        self.assertTrue(np.all(image[region == 1] > 0))
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.canny_edges(self.context, image,
                            options=ssm.canny_options_default(low=0.5, high=0.1))
        self.assertIn("ssm_canny_edges", str(caught.exception))


if __name__ == "__main__":
    unittest.main()
