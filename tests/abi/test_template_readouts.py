"""Python test of the template's head indices and WHO band (the fields both template results
append, include/ssm/ssm.h) through abi/python/ssm.py: a synthetic ellipsoid model with its
triangles, written by the independent .ssm writer of test_model.py. The indices are checked
against their definitions computed here in numpy on the returned template (plane sections as
segment soups), the band against the WHO 2006 table's row."""
import math
import unittest

import numpy as np

import ssm
from test_model import write_ssm
from test_template import AXES, ellipsoid_grid, nearest

RINGS, SEGMENTS = 24, 48


def grid_triangles(m):
    ring = lambda i, j: 1 + (i - 1) * SEGMENTS + j % SEGMENTS  # noqa: E731
    triangles = []
    for j in range(SEGMENTS):
        triangles.append((0, ring(1, j), ring(1, j + 1)))
        triangles.append((m - 1, ring(RINGS - 1, j + 1), ring(RINGS - 1, j)))
    for i in range(1, RINGS - 1):
        for j in range(SEGMENTS):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            triangles += [(a, c, b), (b, c, d)]
    return triangles


def section(points, triangles, point, normal):
    """The plane's crossing segments, one per crossed triangle (a vertex on the plane counts
    as on the positive side), as an (S, 2, 3) array."""
    side = (points - point) @ normal
    segments = []
    for t in triangles:
        ends = []
        for e in range(3):
            a, b = t[e], t[(e + 1) % 3]
            if (side[a] >= 0) != (side[b] >= 0):
                s = side[a] / (side[a] - side[b])
                ends.append(points[a] + (points[b] - points[a]) * s)
        if len(ends) == 2:
            segments.append(ends)
    return np.array(segments)


def chord(segments, centre, direction, normal):
    across = np.cross(normal, direction)
    ts = []
    for p, q in segments - centre:
        bp, bq = p @ across, q @ across
        if (bp >= 0) != (bq >= 0):
            ts.append(p @ direction + bp / (bp - bq) * (q @ direction - p @ direction))
    return max(ts) - min(ts)


def rotate(v, n, angle):
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(n, v) * s + n * (n @ v) * (1 - c)


def head_indices(points, triangles, landmarks):
    """The definitions of ssm.h on a closed mesh (one loop per section)."""
    left, right, nasion, _ = landmarks
    origin = (left + right) / 2
    lateral = (left - right) / np.linalg.norm(left - right)
    up = np.cross(lateral, nasion - origin)
    up /= np.linalg.norm(up)
    forward = np.cross(up, lateral)
    sagittal = section(points, triangles, origin, lateral).reshape(-1, 3)
    glabella = sagittal[np.argmax((sagittal - origin) @ forward)]
    distances = np.linalg.norm(sagittal - glabella, axis=1)
    opisthocranion = sagittal[np.argmax(distances)]
    length = distances.max()
    normal = np.cross(opisthocranion - glabella, lateral)
    normal /= np.linalg.norm(normal)
    loop = section(points, triangles, glabella, normal)
    perimeter = np.linalg.norm(loop[:, 1] - loop[:, 0], axis=1).sum()
    centre = (glabella + opisthocranion) / 2
    axis = (glabella - opisthocranion) / length
    d_plus = chord(loop, centre, rotate(axis, normal, math.pi / 6), normal)
    d_minus = chord(loop, centre, rotate(axis, normal, -math.pi / 6), normal)
    side = (points - origin) @ lateral
    width = np.linalg.norm(points[np.argmax(side)] - points[np.argmin(side)])
    return {"hc": perimeter, "length": length, "width": width,
            "cvai": 100 * abs(d_plus - d_minus) / max(d_plus, d_minus)}


class TemplateReadoutsTest(unittest.TestCase):
    def setUp(self):
        unit = ellipsoid_grid(RINGS, SEGMENTS)
        m = len(unit)
        mean = []
        for x, y, z in unit:
            mean += [AXES[0] * x, AXES[1] * y, AXES[2] * z + 12]
        modes = []
        for axis in range(3):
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
        self.triangles = grid_triangles(m)
        data = write_ssm(mean, modes, [120.0 ** 2, 100.0 ** 2, 90.0 ** 2],
                         triangles=[i for t in self.triangles for i in t], landmarks=landmarks,
                         training_shapes=30)
        self.context = ssm.Context(arena_bytes=1 << 23)
        self.model = ssm.Model(self.context, data)

    def tearDown(self):
        self.model.close()
        self.context.close()

    def landmarks(self, vertices):
        return [np.asarray(vertices[self.ids[name]], np.float64)
                for name in ("porion_left", "porion_right", "nasion", "occiput")]

    def test_indices_follow_their_definitions_and_the_who_row(self):
        options = ssm.template_options_default()
        self.assertEqual(options.age_months, -1)
        self.assertEqual(options.sex, ssm.SEX_UNKNOWN)
        options.age_months, options.sex = 12, ssm.SEX_MALE
        t = self.model.template_from_measurements(118.0, 140.0, 70.0, options)
        r = t.result
        self.assertEqual(r.indices_measured, 1)
        expected = head_indices(np.asarray(t.vertices, np.float64), self.triangles,
                                self.landmarks(t.vertices))
        self.assertAlmostEqual(r.head_circumference_bone_mm, expected["hc"],
                               delta=1e-9 * expected["hc"])
        self.assertAlmostEqual(r.max_length_mm, expected["length"], delta=1e-9)
        self.assertAlmostEqual(r.max_width_mm, expected["width"], delta=1e-9)
        self.assertAlmostEqual(r.cvai_percent, expected["cvai"], delta=1e-9)
        self.assertAlmostEqual(r.indices_cephalic_index, 100 * r.max_width_mm / r.max_length_mm,
                               delta=1e-9)
        self.assertAlmostEqual(r.head_circumference_skin_mm - r.head_circumference_bone_mm,
                               2 * math.pi * 3.0, delta=1e-9)
        # Boys, 12 months (WHO 2006, cm): 3rd 43.65, 50th 46.07, 97th 48.48.
        self.assertAlmostEqual(r.who_p3_mm, 436.5, delta=1e-9)
        self.assertAlmostEqual(r.who_p50_mm, 460.7, delta=1e-9)
        self.assertAlmostEqual(r.who_p97_mm, 484.8, delta=1e-9)
        skin = r.head_circumference_skin_mm
        band = (ssm.WHO_BAND_BELOW_P3 if skin < r.who_p3_mm else
                ssm.WHO_BAND_ABOVE_P97 if skin > r.who_p97_mm else ssm.WHO_BAND_P3_TO_P97)
        self.assertEqual(r.who_band, band, ssm.WHO_BAND_NAMES[r.who_band])

        # The set call carries the same fields.
        set_options = ssm.template_set_options_default()
        set_options.age_months, set_options.sex = 3, ssm.SEX_FEMALE
        s = self.model.template_from_measurement_set(
            {"head_length": 140.0, "head_breadth": 118.0}, set_options).result
        self.assertEqual(s.indices_measured, 1)
        self.assertAlmostEqual(s.who_p50_mm, 395.3, delta=1e-9)  # girls, 3 months: 39.53 cm
        self.assertNotEqual(s.who_band, ssm.WHO_BAND_UNKNOWN)

    def test_age_and_sex_condition_the_prior(self):
        readings = {"nasion_occiput": 150.0, "vertex_height": 76.0}
        plain = self.model.template_from_measurement_set(readings).result
        self.assertEqual(plain.age_prior_applied, 0)
        results = {}
        for age, sex in ((3, ssm.SEX_FEMALE), (20, ssm.SEX_MALE)):
            options = ssm.template_set_options_default()
            options.age_months, options.sex = age, sex
            results[age] = self.model.template_from_measurement_set(readings, options).result
            self.assertEqual(results[age].age_prior_applied, 1)
        girl, boy = results[3], results[20]
        # WHO 2006 (cm): girls 3 months 37.20 / 39.53 / 41.87 (3rd / 50th / 97th): the 50th
        # centile and SD = (P97 - P3) / (2 x 1.880794); the growth curve's index at 0.25 years.
        self.assertAlmostEqual(girl.prior_head_circumference_mm, 395.3, delta=1e-9)
        self.assertAlmostEqual(girl.prior_head_circumference_sd_mm,
                               10 * (41.87 - 37.20) / (2 * 1.880793608), delta=1e-9)
        self.assertAlmostEqual(girl.prior_cephalic_index, 0.5 * (82.75 + 82.41), delta=1e-9)
        hc = ssm.measurement_find("head_circumference")
        # The boy's norm is far larger: so is his template's circumference, the readings kept.
        self.assertGreater(boy.template_mm[hc], girl.template_mm[hc] + 2)
        for r in (girl, boy):
            self.assertLess(max(abs(r.residual_mm[i]) for i in range(r.count)), 2)
        # No readings: the age and sex's mean, with the norm's circumference (bone level).
        options = ssm.template_set_options_default()
        options.age_months, options.sex = 20, ssm.SEX_MALE
        mean = self.model.template_from_measurement_set({}, options).result
        self.assertAlmostEqual(mean.template_mm[hc],
                               boy.prior_head_circumference_mm - 2 * math.pi * 3.0, delta=0.05)
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.template_from_measurement_set({})
        self.assertEqual(caught.exception.status, ssm.ERROR_INVALID_ARGUMENT)

    def test_who_inputs_go_together(self):
        options = ssm.template_options_default()
        options.age_months = 6
        with self.assertRaises(ssm.SsmError) as caught:
            self.model.template_from_measurements(118.0, 140.0, 70.0, options)
        self.assertEqual(caught.exception.status, ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("go together", caught.exception.message)
        t = self.model.template_from_measurements(118.0, 140.0, 70.0)
        self.assertEqual(t.result.who_band, ssm.WHO_BAND_UNKNOWN)
        self.assertEqual(t.result.indices_measured, 1)


if __name__ == "__main__":
    unittest.main()
