// Allowlist config: syntax, errors that name the line, and matching by VID:PID and serial.
#include "device.h"

#include <gtest/gtest.h>

namespace ssmhost {
namespace {

TEST(Allowlist, ParsesEntriesAndComments) {
  std::vector<AllowEntry> out;
  Error e;
  ASSERT_EQ(
      parse_allowlist("# calipers\nwedge hid 1209:C0DE WDG0042\n\n  itn usb 0fe7:4001  # cable\r\n"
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

// instrument= names what a caliper is, for the measurements it may take: the registry's caliper
// kinds, on any caliper line; a tape is typed, never an allowlisted device.
TEST(Allowlist, InstrumentsPerCaliper) {
  std::vector<AllowEntry> out;
  Error e;
  ASSERT_EQ(parse_allowlist("wedge hid 1209:c0de WDG0042 instrument=sliding_caliper\n"
                            "digimatic hid 1209:d161 instrument=spreading_caliper,sliding_caliper\n"
                            "opto serial /dev/ttyUSB0 instrument=spreading_caliper baud=9600\n"
                            "itn usb 0fe7:4001\n",
                            &out, &e),
            SSM_OK)
      << e.message;
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].serial, "WDG0042");
  EXPECT_EQ(out[0].instruments, instrument_bit(SSM_INSTRUMENT_SLIDING_CALIPER));
  EXPECT_EQ(out[1].instruments, kCaliperInstruments);
  EXPECT_EQ(out[2].instruments, instrument_bit(SSM_INSTRUMENT_SPREADING_CALIPER));
  EXPECT_EQ(out[2].baud, 9600);
  EXPECT_EQ(out[3].instruments, kCaliperInstruments);  // unnamed: either caliper kind
  EXPECT_EQ(instrument_list(kCaliperInstruments), "spreading_caliper,sliding_caliper");
  EXPECT_EQ((kCaliperInstruments & instrument_bit(SSM_INSTRUMENT_TAPE)), 0u);
  const std::pair<const char*, const char*> bad[] = {
      {"wedge hid 1:2 instrument=tape\n",
       "line 1: instrument tape: the drivers read calipers; a tape measure is typed"},
      {"opto serial /dev/ttyS0 instrument=ruler\n",
       "instrument 'ruler' is not spreading_caliper or sliding_caliper"},
      {"wedge hid 1:2 instrument=\n", "instrument '' is not"},
      {"wedge hid 1:2 instrument=sliding_caliper instrument=spreading_caliper\n",
       "instrument= is given twice"},
      {"scanner usb 1:2 instrument=sliding_caliper\n", "instrument= is for calipers"},
  };
  for (const auto& [text, says] : bad) {
    EXPECT_EQ(parse_allowlist(text, &out, &e), SSM_ERROR_MALFORMED) << text;
    EXPECT_NE(e.message.find(says), std::string::npos) << text << ": " << e.message;
  }
}

TEST(Allowlist, MatchesVidPidAndSerial) {
  AllowEntry any;
  any.driver = DriverKind::kWedge;
  any.transport = Transport::kHid;
  any.vid = 0x1209;
  any.pid = 0xC0DE;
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

TEST(Allowlist, SerialPortEntriesNextToUsbOnes) {
  std::vector<AllowEntry> out;
  Error e;
  ASSERT_EQ(
      parse_allowlist("wedge hid 1209:c0de\n"
                      "opto serial /dev/serial/by-id/usb-FTDI_TTL232R-if00-port0  # Opto cable\n"
                      "opto\tserial /dev/ttyACM0 baud=9600 request=PRI unit=in ident=none\r\n"
                      "itn usb 0fe7:4001 SN1\n",
                      &out, &e),
      SSM_OK)
      << e.message;
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].driver, DriverKind::kWedge);
  EXPECT_EQ(out[1].driver, DriverKind::kOpto);
  EXPECT_EQ(out[1].transport, Transport::kSerial);
  EXPECT_EQ(out[1].path, "/dev/serial/by-id/usb-FTDI_TTL232R-if00-port0");
  EXPECT_EQ(out[1].baud, 4800);
  EXPECT_EQ(out[1].request, "?");
  EXPECT_FALSE(out[1].inch);
  EXPECT_EQ(out[1].ident, "ID?");
  EXPECT_EQ(out[2].path, "/dev/ttyACM0");
  EXPECT_EQ(out[2].baud, 9600);
  EXPECT_EQ(out[2].request, "PRI");
  EXPECT_TRUE(out[2].inch);
  EXPECT_EQ(out[2].ident, "");
  EXPECT_EQ(out[3].driver, DriverKind::kItn);
  EXPECT_EQ(out[3].serial, "SN1");
  EXPECT_STREQ(driver_name(DriverKind::kOpto), "opto");
  EXPECT_STREQ(transport_name(Transport::kSerial), "serial");
  EXPECT_EQ(&transport_ops(Transport::kSerial), &serial_transport());

  struct Case {
    const char* text;
    const char* says;
  } cases[] = {
      {"opto serial\n", "expected 'opto serial <tty path>"},
      {"opto usb 0fe7:4001\n", "needs transport serial"},
      {"wedge serial /dev/ttyUSB0\n", "needs transport serial and only it"},
      {"\n\nopto serial ttyUSB0\n", "line 3: serial port 'ttyUSB0' must be an absolute path"},
      {"opto serial /dev/ttyUSB0 baud=4801\n", "baud must be one of"},
      {"opto serial /dev/ttyUSB0 baud=\n", "is not baud=N"},
      {"opto serial /dev/ttyUSB0 request=GET\n", "request must be ? or PRI"},
      {"opto serial /dev/ttyUSB0 unit=cm\n", "unit must be mm or in"},
      {"opto serial /dev/ttyUSB0 parity=odd\n", "'parity=odd' is not"},
      {"opto serial /dev/ttyUSB0 9600\n", "'9600' is not"}};
  for (const Case& c : cases) {
    EXPECT_EQ(parse_allowlist(c.text, &out, &e), SSM_ERROR_MALFORMED) << c.text;
    EXPECT_NE(e.message.find(c.says), std::string::npos) << e.message;
  }
}

TEST(Allowlist, SerialMatchesByPath) {
  AllowEntry opto;
  opto.driver = DriverKind::kOpto;
  opto.transport = Transport::kSerial;
  opto.path = "/dev/ttyUSB0";
  DeviceInfo d;
  d.transport = Transport::kSerial;
  d.path = "/dev/ttyUSB0";
  EXPECT_TRUE(allow_matches(opto, d));
  EXPECT_EQ(d.id(), "serial:/dev/ttyUSB0");
  d.path = "/dev/ttyUSB1";
  EXPECT_FALSE(allow_matches(opto, d));
  d.path = "/dev/ttyUSB0";
  d.transport = Transport::kUsb;
  EXPECT_FALSE(allow_matches(opto, d));
}

}  // namespace
}  // namespace ssmhost
