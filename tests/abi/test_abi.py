"""Python tests of the C ABI through abi/python/ssm.py (run by scripts/test via ctest)."""
import ctypes
import os
import re
import unittest

import ssm

HEADER = os.path.join(os.path.dirname(__file__), "..", "..", "include", "ssm", "ssm.h")


class VersionAndStatus(unittest.TestCase):
    def test_version_matches_header(self):
        with open(HEADER) as header:
            text = header.read()
        major, minor, patch = (int(re.search(rf"#define SSM_VERSION_{k} (\d+)", text).group(1))
                               for k in ("MAJOR", "MINOR", "PATCH"))
        self.assertEqual(ssm.version(), major * 10000 + minor * 100 + patch)
        self.assertEqual(ssm.version_string(), f"{major}.{minor}.{patch}")

    def test_status_names_match_header_enum(self):
        with open(HEADER) as header:
            text = header.read()
        body = re.search(r"typedef enum ssm_status \{(.*?)\} ssm_status;", text, re.S).group(1)
        enum = dict((int(v), n) for n, v in re.findall(r"^\s*(SSM_\w+) = (\d+),", body, re.M))
        count = int(re.search(r"SSM_STATUS_COUNT = (\d+)", text).group(1))
        self.assertEqual(count, ssm.STATUS_COUNT)
        self.assertEqual(sorted(enum), list(range(count)))
        for code in range(count):
            self.assertEqual(ssm.status_name(code), enum[code])
            self.assertTrue(ssm.status_str(code))
        self.assertEqual(ssm.status_name(count), "SSM_STATUS_UNKNOWN")
        self.assertEqual(ssm.status_name(-1), "SSM_STATUS_UNKNOWN")

    def test_every_exported_function_is_bound(self):
        with open(HEADER) as header:
            text = header.read()
        declared = set(re.findall(r"SSM_API [^;(]*?\b(ssm_\w+)\(", text))
        self.assertGreater(len(declared), 10)
        with open(ssm.__file__) as module:
            source = module.read()
        missing = sorted(n for n in declared if f"lib.{n}.argtypes" not in source)
        self.assertEqual(missing, [], "exported functions without a ctypes binding")


class ContextLifecycle(unittest.TestCase):
    def test_create_use_destroy(self):
        messages = []
        with ssm.Context(arena_bytes=1 << 16, log=lambda lvl, m: messages.append((lvl, m)),
                         log_level=ssm.LOG_DEBUG) as context:
            usage = context.memory_usage()
            self.assertEqual(usage.arena_capacity, 1 << 16)
            self.assertEqual(usage.arena_used, 0)
            self.assertGreaterEqual(usage.block_bytes, ssm.context_memory_required(
                ssm.context_options_default()) - (64 << 20) + (1 << 16))
            self.assertEqual(context.last_error(), "")
        self.assertTrue(any("ssm_context_create" in m for _, m in messages))
        self.assertTrue(any("ssm_context_destroy" in m for _, m in messages))

    def test_memory_required_grows_with_arena(self):
        small = ssm.context_options_default()
        small.arena_bytes = 1000
        large = ssm.context_options_default()
        large.arena_bytes = 2000
        self.assertEqual(ssm.context_memory_required(large) - ssm.context_memory_required(small),
                         1000)

    def test_too_small_block(self):
        options = ssm.context_options_default()
        options.arena_bytes = 4096
        size = ssm.context_memory_required(options)
        block = ctypes.create_string_buffer(size)
        handle = ctypes.c_void_p()
        status = ssm.lib.ssm_context_create(block, size - 1, ctypes.byref(options),
                                            ctypes.byref(handle))
        self.assertEqual(status, ssm.ERROR_BUFFER_TOO_SMALL)
        self.assertIsNone(handle.value)
        self.assertIn(f"{size - 1} bytes", ssm.last_error())

    def test_double_destroy_is_reported(self):
        context = ssm.Context(arena_bytes=0)
        handle = context.handle
        context.close()
        self.assertEqual(ssm.lib.ssm_context_destroy(handle), ssm.ERROR_INVALID_HANDLE)
        self.assertIn("destroyed", ssm.last_error())

    def test_error_message_of_a_failed_call_stays_on_the_context(self):
        with ssm.Context(arena_bytes=0) as context:
            usage = ssm.MemoryUsage(struct_size=3)
            status = ssm.lib.ssm_context_memory_usage(context.handle, ctypes.byref(usage))
            self.assertEqual(status, ssm.ERROR_VERSION_MISMATCH)
            self.assertIn("struct_size is 3", context.last_error())
            context.clear_error()
            self.assertEqual(context.last_error(), "")

    def test_bad_options(self):
        options = ssm.context_options_default()
        options.struct_size = 8
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.context_memory_required(options)
        self.assertEqual(caught.exception.status, ssm.ERROR_VERSION_MISMATCH)
        self.assertIn("struct_size is 8", caught.exception.message)
        options = ssm.context_options_default()
        options.log_level = 99
        with self.assertRaises(ssm.SsmError) as caught:
            ssm.context_memory_required(options)
        self.assertEqual(caught.exception.status, ssm.ERROR_INVALID_ARGUMENT)
        self.assertIn("log_level 99", caught.exception.message)

    def test_set_log_callback(self):
        seen = []
        with ssm.Context(arena_bytes=0) as context:
            context.set_log_callback(lambda lvl, m: seen.append(m), ssm.LOG_ERROR)
            usage = ssm.MemoryUsage(struct_size=0)
            ssm.lib.ssm_context_memory_usage(context.handle, ctypes.byref(usage))
            with self.assertRaises(ssm.SsmError) as caught:
                context.set_log_callback(None, 17)
            self.assertEqual(caught.exception.status, ssm.ERROR_INVALID_ARGUMENT)
        self.assertTrue(any("struct_size" in m for m in seen))


class NullAndGarbageArguments(unittest.TestCase):
    """Every ABI function given NULL returns an error status with a message, never crashes."""

    def assert_fails(self, status, expected, fragment):
        self.assertEqual(status, expected, ssm.status_name(status))
        self.assertIn(fragment, ssm.last_error())

    def test_nulls(self):
        L = ssm.lib
        size = ctypes.c_size_t()
        handle = ctypes.c_void_p()
        self.assert_fails(L.ssm_context_options_default(None), ssm.ERROR_NULL_ARGUMENT, "NULL")
        self.assert_fails(L.ssm_context_memory_required(None, None), ssm.ERROR_NULL_ARGUMENT,
                          "out_bytes")
        self.assert_fails(L.ssm_context_create(None, 0, None, ctypes.byref(handle)),
                          ssm.ERROR_NULL_ARGUMENT, "memory block is NULL")
        block = ctypes.create_string_buffer(64)
        self.assert_fails(L.ssm_context_create(block, 64, None, None), ssm.ERROR_NULL_ARGUMENT,
                          "out_context")
        self.assert_fails(L.ssm_context_create(block, 0, None, ctypes.byref(handle)),
                          ssm.ERROR_BUFFER_TOO_SMALL, "0 bytes")
        self.assert_fails(L.ssm_context_destroy(None), ssm.ERROR_NULL_ARGUMENT, "context is NULL")
        self.assert_fails(L.ssm_clear_error(None), ssm.ERROR_NULL_ARGUMENT, "context is NULL")
        self.assert_fails(L.ssm_context_memory_usage(None, None), ssm.ERROR_NULL_ARGUMENT,
                          "context is NULL")
        self.assert_fails(L.ssm_context_set_log_callback(None, ssm.LOG_FN(), None, 0),
                          ssm.ERROR_NULL_ARGUMENT, "context is NULL")
        self.assert_fails(L.ssm_crc32c(None, 5, 0, None), ssm.ERROR_NULL_ARGUMENT, "out_crc")
        out = ctypes.c_uint32()
        self.assert_fails(L.ssm_crc32c(None, 5, 0, ctypes.byref(out)), ssm.ERROR_NULL_ARGUMENT,
                          "data is NULL")
        self.assertEqual(L.ssm_crc32c(None, 0, 7, ctypes.byref(out)), ssm.OK)
        self.assertEqual(out.value, 7)
        self.assertIsNotNone(L.ssm_last_error(None))

    def test_not_a_context(self):
        garbage = ctypes.create_string_buffer(b"\x01" * 4096)
        status = ssm.lib.ssm_context_destroy(ctypes.cast(garbage, ctypes.c_void_p))
        self.assertEqual(status, ssm.ERROR_INVALID_HANDLE)
        self.assertIn("not an ssm_context", ssm.last_error())
        with ssm.Context(arena_bytes=0) as context:
            self.assertEqual(context.last_error(), "")
            usage = ssm.MemoryUsage(struct_size=ctypes.sizeof(ssm.MemoryUsage))
            self.assertEqual(ssm.lib.ssm_context_memory_usage(context.handle, None),
                             ssm.ERROR_NULL_ARGUMENT)
            self.assertIn("out_usage is NULL", context.last_error())
            self.assertEqual(ssm.lib.ssm_context_memory_usage(context.handle,
                                                              ctypes.byref(usage)), ssm.OK)


class Checksums(unittest.TestCase):
    def test_crc32c_known_vectors(self):
        # RFC 3720 (iSCSI) B.4 test vectors and the common check value.
        self.assertEqual(ssm.crc32c(b"123456789"), 0xE3069283)
        self.assertEqual(ssm.crc32c(bytes(32)), 0x8A9136AA)
        self.assertEqual(ssm.crc32c(b"\xff" * 32), 0x62A8AB43)
        self.assertEqual(ssm.crc32c(bytes(range(32))), 0x46DD794E)
        self.assertEqual(ssm.crc32c(bytes(range(31, -1, -1))), 0x113FDB5C)

    def test_crc32c_continues(self):
        data = os.urandom(1000)
        self.assertEqual(ssm.crc32c(data[400:], ssm.crc32c(data[:400])), ssm.crc32c(data))


if __name__ == "__main__":
    unittest.main()
