"""Python tests of the ABI's refusals: rays Embree cannot trace, stale handles, SSM_ERROR_BUSY."""
import ctypes
import unittest

import numpy as np

import ssm

OCTAHEDRON_V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                        np.float32)
OCTAHEDRON_T = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5],
                         [3, 1, 5], [0, 3, 5]], np.uint32)


class HugeRays(unittest.TestCase):
    def setUp(self):
        self.context = ssm.Context(arena_bytes=1 << 22, thread_count=1)
        self.scene = ssm.Scene(self.context, OCTAHEDRON_V, OCTAHEDRON_T)

    def tearDown(self):
        self.scene.close()
        self.context.close()

    def test_huge_direction_is_refused_not_aborted(self):
        # This aborted the interpreter in Embree's ray.valid() assertion.
        with self.assertRaises(ssm.SsmError) as caught:
            self.scene.first_hits([[0, 0, 3]], [[0, 0, -2e18]])
        self.assertEqual(caught.exception.status, ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("ray 0 direction z is -2e+18", caught.exception.message)
        with self.assertRaises(ssm.SsmError):
            self.scene.all_hits([0, 0, 3], [0, 0, -2e18])
        with self.assertRaises(ssm.SsmError) as caught:
            self.scene.thickness([[0, 0, 2e18]], [[0, 0, -1]])
        self.assertIn("ray 0 origin z", caught.exception.message)
        # The scene still answers.
        hits = self.scene.first_hits([[0, 0, 3]], [[0, 0, -1]])
        self.assertAlmostEqual(hits.t[0], 2.0, places=5)


class StaleHandles(unittest.TestCase):
    def test_busy_is_a_named_status(self):
        self.assertEqual(ssm.ERROR_BUSY, 19)
        self.assertEqual(ssm.status_name(ssm.ERROR_BUSY), "SSM_ERROR_BUSY")

    def test_destroyed_context_handle_in_a_reused_block_stays_invalid(self):
        L = ssm.lib  # the raw calls, to reuse one block
        block = ctypes.create_string_buffer(1 << 21)
        opts = ssm.ContextOptions()
        ssm._check(ssm.lib.ssm_context_options_default(ctypes.byref(opts)))
        opts.arena_bytes = 1 << 20
        first = ctypes.c_void_p()
        self.assertEqual(L.ssm_context_create(block, len(block), ctypes.byref(opts),
                                              ctypes.byref(first)), ssm.OK)
        self.assertEqual(L.ssm_context_destroy(first), ssm.OK)
        second = ctypes.c_void_p()
        self.assertEqual(L.ssm_context_create(block, len(block), ctypes.byref(opts),
                                              ctypes.byref(second)), ssm.OK)
        self.assertNotEqual(first.value, second.value)
        self.assertEqual(L.ssm_context_destroy(first), ssm.ERROR_INVALID_HANDLE)
        self.assertIn("context was destroyed", ssm.last_error())
        self.assertEqual(L.ssm_context_destroy(second), ssm.OK)


if __name__ == "__main__":
    unittest.main()
