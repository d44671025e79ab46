"""Runs the README's Python example (abi/python/examples/template_to_stl.py, which the README's
"Python" section lists verbatim) and checks the STL it writes against the kernel called here:
binary STL of 84 + 50 * T bytes, T the model's triangle count, every corner the template's
float32 vertex in the model's triangle order, unit normals facing the corners' winding."""
import os
import re
import subprocess
import sys
import tempfile
import unittest

import numpy as np

import ssm

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
EXAMPLE = os.path.join(ROOT, "abi", "python", "examples", "template_to_stl.py")
MODEL = os.path.join(ROOT, "data", "models", "infant-neurocranium.ssm")


def readme_python_listing():
    with open(os.path.join(ROOT, "README.md")) as readme:
        text = readme.read()
    section = re.search(r"^## Python\n(.*?)(?=^## )", text, re.M | re.S)
    if section is None:
        raise AssertionError("README.md has no '## Python' section")
    listing = re.search(r"^```python\n(.*?)^```$", section.group(1), re.M | re.S)
    if listing is None:
        raise AssertionError("README.md's Python section has no ```python listing")
    return listing.group(1)


class ReadmeExample(unittest.TestCase):
    def test_the_readme_lists_the_example_file(self):
        with open(EXAMPLE) as example:
            self.assertEqual(readme_python_listing(), example.read())

    def test_the_example_writes_the_template_as_binary_stl(self):
        with tempfile.TemporaryDirectory() as scratch:
            out = os.path.join(scratch, "template.stl")
            env = dict(os.environ)
            env["PYTHONPATH"] = os.pathsep.join(
                [os.path.join(ROOT, "abi", "python")] +
                ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
            run = subprocess.run([sys.executable, EXAMPLE, out], cwd=ROOT, env=env,
                                 capture_output=True, text=True, timeout=120)
            self.assertEqual(run.returncode, 0, run.stderr)
            self.assertIn(f"{out}: ", run.stdout)
            with open(out, "rb") as f:
                stl = f.read()
            # Written by rename: nothing but the STL is left in the directory.
            self.assertEqual(os.listdir(scratch), ["template.stl"])
        # The kernel, called here with the example's readings.
        with open(MODEL, "rb") as f:
            data = f.read()
        with ssm.Context(arena_bytes=ssm.model_memory_required(data)) as context:
            with ssm.Model(context, data) as model:
                triangle_count = model.info().triangle_count
                triangles = np.array(model.triangles())
                template = model.template_from_measurements(95.0, 114.0, 111.0)
        self.assertGreater(triangle_count, 0)
        self.assertEqual(len(stl), 84 + 50 * triangle_count)
        self.assertEqual(int(np.frombuffer(stl, "<u4", count=1, offset=80)[0]), triangle_count)
        record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
        self.assertEqual(record.itemsize, 50)
        records = np.frombuffer(stl, record, count=triangle_count, offset=84)
        np.testing.assert_array_equal(records["corners"], template.vertices[triangles])
        np.testing.assert_array_equal(records["attribute"], 0)
        corners = records["corners"].astype(np.float64)
        winding = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        normals = records["normal"].astype(np.float64)
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
        self.assertTrue(np.all(np.sum(normals * winding, axis=1) > 0))


if __name__ == "__main__":
    unittest.main()
