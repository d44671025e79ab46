// Whether this test binary is built with AddressSanitizer (the second run of scripts/test, 5-10x
// slower): tests whose full-size case takes minutes use a smaller one there.
#pragma once

namespace ssm::test {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif

}  // namespace ssm::test
