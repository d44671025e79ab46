// Allowlist config: syntax, errors that name the line, and matching by VID:PID and serial.
#include "device.h"

#include <gtest/gtest.h>

namespace ssmhost {
namespace {

TEST(Allowlist, ParsesEntriesAndComments) {
  std::vector<AllowEntry> out;
  Error e;
  ASSERT_EQ(parse_allowlist("# calipers\nwedge hid 1209:C0DE WDG0042\n\n  itn usb 0fe7:4001  # cable\r\n"
                            "digimatic hid 1209:d161\nscanner usb 1234:5678\n",
                            &out, &e),
            SSM_OK)
      << e.message;
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].driver, DriverKind::kWedge);
  EXPECT_EQ(out[0].vid, 0x1209);
  EXPECT_EQ(out[0].pid, 0xC0DE);
  EXPECT_EQ(out[0].serial, "WDG0042");
  EXPECT_EQ(out[1].driver, DriverKind::kItn);
  EXPECT_EQ(out[1].transport, Transport::kUsb);
  EXPECT_TRUE(out[1].serial.empty());
  EXPECT_EQ(out[3].driver, DriverKind::kScanner);
}

TEST(Allowlist, ErrorsNameTheLine) {
  std::vector<AllowEntry> out;
  Error e;
  struct Case {
    const char* text;
    const char* says;
  } cases[] = {{"wedge hid\n", "line 1"},
               {"\nfoo hid 1:2\n", "unknown driver 'foo'"},
               {"wedge ble 1:2\n", "hid or usb"},
               {"wedge hid 12345:1\n", "not <vid>:<pid>"},
               {"wedge hid 1g:1\n", "not <vid>:<pid>"},
               {"itn hid 0fe7:4001\n", "needs transport usb"},
               {"wedge hid 1:2 a b\n", "line 1"}};
  for (const Case& c : cases) {
    EXPECT_EQ(parse_allowlist(c.text, &out, &e), SSM_ERROR_MALFORMED) << c.text;
    EXPECT_NE(e.message.find(c.says), std::string::npos) << e.message;
  }
  EXPECT_EQ(read_allowlist_file("/nonexistent/allow.conf", &out, &e), SSM_ERROR_IO);
}

TEST(Allowlist, MatchesVidPidAndSerial) {
  AllowEntry any{DriverKind::kWedge, Transport::kHid, 0x1209, 0xC0DE, ""};
  AllowEntry one = any;
  one.serial = "A1";
  DeviceInfo d;
  d.transport = Transport::kHid;
  d.vid = 0x1209;
  d.pid = 0xC0DE;
  d.serial = "A1";
  EXPECT_TRUE(allow_matches(any, d));
  EXPECT_TRUE(allow_matches(one, d));
  d.serial = "B2";
  EXPECT_TRUE(allow_matches(any, d));
  EXPECT_FALSE(allow_matches(one, d));
  d.transport = Transport::kUsb;
  EXPECT_FALSE(allow_matches(any, d));
  d.transport = Transport::kHid;
  d.pid = 0xC0DF;
  EXPECT_FALSE(allow_matches(any, d));
}

}  // namespace
}  // namespace ssmhost
