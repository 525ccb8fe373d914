// The master's SDO client and start-up commissioning (master/sdo_client.hpp,
// master/drive_commissioning.hpp) against a small SDO server written here with the shared
// codec's server side: exact request frames, segmented transfers and their toggles, aborts in
// both directions, time-outs, and the commissioning's refusals, each one line.
#include "kiwi_controller/master/drive_commissioning.hpp"
#include "kiwi_controller/master/sdo_client.hpp"

#include <gtest/gtest.h>

#include <map>
#include <utility>
#include <vector>

using namespace kiwi_controller::master;

namespace {

// A server holding byte strings by (index, subindex); read-only unless listed writable.
struct TestServer {
  std::uint8_t node_id = 1;
  std::map<std::pair<int, int>, std::vector<std::uint8_t>> objects;
  std::map<std::pair<int, int>, bool> writable;
  bool silent = false;       // answers nothing (a drive still booting, or none)
  bool bad_toggle = false;   // answers upload segments with the wrong toggle
  std::vector<kiwi_can_frame_t> requests;
  // transfer in progress
  std::pair<int, int> key{0, 0};
  std::vector<std::uint8_t> buffer;
  std::size_t offset = 0;
  std::uint8_t toggle = 0;

  void setU32(int index, int sub, std::uint32_t v, int size = 4) {
    std::vector<std::uint8_t> b;
    for (int i = 0; i < size; ++i) b.push_back(std::uint8_t(v >> (8 * i)));
    objects[{index, sub}] = b;
  }
  void setText(int index, int sub, const std::string& text) { objects[{index, sub}].assign(text.begin(), text.end()); }

  std::vector<kiwi_can_frame_t> handle(const kiwi_can_frame_t& f) {
    std::vector<kiwi_can_frame_t> out;
    kiwi_sdo_msg_t m;
    if (silent || kiwi_sdo_decode_request(&f, node_id, &m) != KIWI_CO_OK) return out;
    requests.push_back(f);
    kiwi_can_frame_t r;
    auto abort = [&](std::uint32_t code) {
      kiwi_sdo_encode_abort(&r, KIWI_SDO_COB_RESPONSE, node_id, m.index, m.subindex, code);
      out.push_back(r);
    };
    if (m.kind == KIWI_SDO_REQ_UPLOAD_INITIATE) {
      key = {m.index, m.subindex};
      auto it = objects.find(key);
      if (it == objects.end()) return abort(KIWI_SDO_ABORT_NO_OBJECT), out;
      buffer = it->second;
      if (buffer.size() <= 4) {
        kiwi_sdo_encode_upload_expedited(&r, node_id, m.index, m.subindex, buffer.data(), std::uint8_t(buffer.size()));
      } else {
        kiwi_sdo_encode_upload_initiate_response(&r, node_id, m.index, m.subindex, std::uint32_t(buffer.size()));
        offset = 0;
        toggle = 0;
      }
      out.push_back(r);
    } else if (m.kind == KIWI_SDO_REQ_UPLOAD_SEGMENT) {
      const std::size_t n = std::min<std::size_t>(7, buffer.size() - offset);
      const std::uint8_t last = offset + n == buffer.size();
      kiwi_sdo_encode_upload_segment(&r, node_id, bad_toggle ? !m.toggle : m.toggle, buffer.data() + offset,
                                     std::uint8_t(n), last);
      offset += n;
      out.push_back(r);
    } else if (m.kind == KIWI_SDO_REQ_DOWNLOAD_INITIATE) {
      key = {m.index, m.subindex};
      if (!objects.count(key)) return abort(KIWI_SDO_ABORT_NO_OBJECT), out;
      if (!writable[key]) return abort(KIWI_SDO_ABORT_READ_ONLY), out;
      if (m.expedited) objects[key].assign(m.data, m.data + m.len);
      else buffer.clear();
      kiwi_sdo_encode_download_response(&r, node_id, m.index, m.subindex);
      out.push_back(r);
    } else if (m.kind == KIWI_SDO_REQ_DOWNLOAD_SEGMENT) {
      buffer.insert(buffer.end(), m.data, m.data + m.len);
      if (m.last) objects[key] = buffer;
      kiwi_sdo_encode_download_segment_response(&r, node_id, m.toggle);
      out.push_back(r);
    }
    return out;
  }
};

// A CiA 402 drive's mandatory objects.
TestServer driveServer(std::uint8_t node_id) {
  TestServer s;
  s.node_id = node_id;
  s.setU32(0x1000, 0, 0x00020192);
  s.setU32(0x1018, 0, 4, 1);
  s.setU32(0x1018, 1, 0x4B495749);
  s.setU32(0x1018, 2, 0x00000402);
  s.setU32(0x1018, 3, 0x00010000 + node_id);
  s.setU32(0x1018, 4, 1000 + node_id);
  s.setText(0x1008, 0, "kiwi_servo test drive");
  s.setU32(0x1017, 0, 100, 2);
  s.setU32(0x6076, 0, 150);  // rated torque [mN m], read when the force budget is on
  s.writable[{0x1017, 0}] = true;
  // the kiwi default mapping the kiwi profile checks (kiwi_canopen.h KIWI_CO_MAP_*)
  const std::vector<std::pair<int, std::vector<std::uint32_t>>> maps = {
      {0x1600, {0x60400010, 0x60FF0020, 0x60600008}},
      {0x1602, {0x60B20010, 0x60E00010, 0x60E10010}},
      {0x1A00, {0x60640020, 0x20040010, 0x60410010}},
      {0x1A01, {0x20020010, 0x20050010, 0x20010010, 0x20030010}}};
  for (const auto& m : maps) {
    s.setU32(m.first, 0, static_cast<std::uint32_t>(m.second.size()), 1);
    for (std::size_t i = 0; i < m.second.size(); ++i) s.setU32(m.first, static_cast<int>(i + 1), m.second[i]);
  }
  // the PDO communication objects: default COB-IDs, RPDOs event driven (255), TPDOs type 1
  const std::vector<std::pair<int, std::uint32_t>> comms = {
      {0x1400, 0x200}, {0x1401, 0x300}, {0x1402, 0x400}, {0x1800, 0x180}, {0x1801, 0x280}};
  for (const auto& c : comms) {
    s.setU32(c.first, 1, c.second + node_id);
    s.setU32(c.first, 2, c.first < 0x1800 ? 255 : 1, 1);
  }
  s.writable[{0x1801, 2}] = true;
  return s;
}

// Runs one client transfer against servers in lockstep, 1 ms per step; returns the time taken.
double run(SdoClient& client, std::vector<TestServer*> servers, double& t) {
  const double start = t;
  kiwi_can_frame_t f;
  for (int i = 0; i < 100000; ++i) {
    while (client.nextFrame(f))
      for (TestServer* s : servers)
        for (const kiwi_can_frame_t& r : s->handle(f)) client.onFrame(r, t);
    if (!client.busy()) break;
    t += 0.001;
    client.onTime(t);
  }
  while (client.nextFrame(f))
    for (TestServer* s : servers) s->handle(f);
  return t - start;
}

double run(DriveCommissioner& c, std::vector<TestServer*> servers, double& t, double answer_after_s = 0.0) {
  const double start = t;
  kiwi_can_frame_t f;
  for (int i = 0; i < 1000000 && !c.finished(); ++i) {
    for (TestServer* s : servers) s->silent = (t - start) < answer_after_s;
    c.step(t);
    while (c.nextFrame(f))
      for (TestServer* s : servers)
        for (const kiwi_can_frame_t& r : s->handle(f)) c.onFrame(r, t);
    t += 0.001;
  }
  return t - start;
}

MasterConfig threeDrives() { return MasterConfig{}; }

}  // namespace

TEST(SdoClient, ExpeditedUploadFrames) {
  TestServer s = driveServer(2);
  SdoClient client(0.5);
  double t = 0.0;
  client.startUpload(2, 0x1000, 0, t);
  run(client, {&s}, t);
  ASSERT_EQ(client.state(), SdoState::kDone) << client.describe();
  EXPECT_EQ(client.valueU32(), 0x00020192u);
  ASSERT_EQ(s.requests.size(), 1u);
  const kiwi_can_frame_t& r = s.requests[0];
  EXPECT_EQ(r.id, 0x602u);
  EXPECT_EQ(r.dlc, 8);
  const std::uint8_t expected[8] = {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(r.data[i], expected[i]) << i;
}

TEST(SdoClient, SegmentedUploadAlternatesTheToggle) {
  TestServer s = driveServer(1);
  SdoClient client(0.5);
  double t = 0.0;
  client.startUpload(1, 0x1008, 0, t);
  run(client, {&s}, t);
  ASSERT_EQ(client.state(), SdoState::kDone) << client.describe();
  EXPECT_EQ(std::string(client.data().begin(), client.data().end()), "kiwi_servo test drive");
  // initiate, then 21 bytes in 3 segments: toggle 0, 1, 0 (0x60, 0x70, 0x60)
  ASSERT_EQ(s.requests.size(), 4u);
  EXPECT_EQ(s.requests[1].data[0], 0x60);
  EXPECT_EQ(s.requests[2].data[0], 0x70);
  EXPECT_EQ(s.requests[3].data[0], 0x60);
}

TEST(SdoClient, ServerAbortEndsTheTransferWithItsCode) {
  TestServer s = driveServer(1);
  SdoClient client(0.5);
  double t = 0.0;
  client.startUpload(1, 0x2345, 7, t);
  run(client, {&s}, t);
  EXPECT_EQ(client.state(), SdoState::kAborted);
  EXPECT_EQ(client.abortCode(), 0x06020000u);
  EXPECT_EQ(client.describe(), "node 1 0x2345:07: abort 0x06020000 (object does not exist in the object dictionary)");
  client.startDownloadU32(1, 0x1000, 0, 5, 4, t);
  run(client, {&s}, t);
  EXPECT_EQ(client.abortCode(), 0x06010002u) << "read-only";
}

TEST(SdoClient, TimeoutSendsAnAbortToTheServer) {
  TestServer s = driveServer(3);
  s.silent = true;
  SdoClient client(0.25);
  double t = 0.0;
  client.startUpload(3, 0x1000, 0, t);
  kiwi_can_frame_t f;
  ASSERT_TRUE(client.nextFrame(f));
  EXPECT_EQ(f.id, 0x603u);
  client.onTime(0.25);
  EXPECT_TRUE(client.busy()) << "not before the timeout";
  client.onTime(0.2501);
  EXPECT_EQ(client.state(), SdoState::kTimedOut);
  ASSERT_TRUE(client.nextFrame(f));
  EXPECT_EQ(f.id, 0x603u);
  EXPECT_EQ(f.data[0], 0x80);
  EXPECT_EQ(kiwi_co_get_u32(&f.data[4]), 0x05040000u);
  EXPECT_EQ(client.describe(), "node 3 0x1000:00: no SDO answer within 0.25 s");
}

TEST(SdoClient, WrongToggleFromTheServerIsAborted) {
  TestServer s = driveServer(1);
  s.bad_toggle = true;
  SdoClient client(0.5);
  double t = 0.0;
  client.startUpload(1, 0x1008, 0, t);
  run(client, {&s}, t);
  EXPECT_EQ(client.state(), SdoState::kAborted);
  EXPECT_EQ(client.abortCode(), 0x05030000u);
  EXPECT_EQ(s.requests.back().data[0], 0x80) << "the client told the server";
}

TEST(SdoClient, SegmentedDownloadDeliversEveryByte) {
  TestServer s = driveServer(1);
  s.setText(0x2000, 1, "");
  s.writable[{0x2000, 1}] = true;
  const std::string text = "a name of 17 char";
  SdoClient client(0.5);
  double t = 0.0;
  client.startDownload(1, 0x2000, 1, reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), t);
  run(client, {&s}, t);
  ASSERT_EQ(client.state(), SdoState::kDone) << client.describe();
  EXPECT_EQ(std::string(s.objects[{0x2000, 1}].begin(), s.objects[{0x2000, 1}].end()), text);
  ASSERT_EQ(s.requests.size(), 4u);  // initiate (size 17) + 7 + 7 + 3 bytes
  EXPECT_EQ(s.requests[0].data[0], 0x21);
  EXPECT_EQ(kiwi_co_get_u32(&s.requests[0].data[4]), 17u);
  EXPECT_EQ(s.requests[3].data[0], 0x00 | (4 << 1) | 1) << "toggle 0, 4 bytes unused, last";
}

TEST(Commissioning, IdentifiesThreeDrivesAndWritesTheHeartbeat) {
  TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
  CommissioningConfig config;
  config.heartbeat_period_ms = 50;
  ASSERT_EQ(validate(config, 3, 0.3), "");
  DriveCommissioner commissioner(threeDrives(), config);
  double t = 0.0;
  run(commissioner, {&a, &b, &c}, t);
  ASSERT_TRUE(commissioner.ok()) << commissioner.error();
  for (int i = 0; i < 3; ++i) {
    const DriveIdentity& id = commissioner.identity(i);
    EXPECT_TRUE(id.identified);
    EXPECT_EQ(id.device_type, 0x00020192u);
    EXPECT_EQ(id.vendor_id, 0x4B495749u);
    EXPECT_EQ(id.revision, 0x00010001u + i);
    EXPECT_EQ(id.serial, 1001u + i);
    EXPECT_EQ(id.device_name, "kiwi_servo test drive");
  }
  const std::vector<std::uint8_t> fifty_ms = {50, 0};
  for (TestServer* s : {&a, &b, &c}) EXPECT_EQ((s->objects[std::make_pair(0x1017, 0)]), fifty_ms);
  EXPECT_EQ(describeIdentity(2, commissioner.identity(1)),
            "node 2: kiwi_servo test drive, device type 0x00020192, vendor 0x4B495749 product 0x00000402 revision "
            "0x00010002 serial 0x000003EA, heartbeat 50 ms");
}

TEST(Commissioning, RefusesADriveThatIsNotCia402) {
  TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
  b.setU32(0x1000, 0, 0x00000191);  // CiA 401 I/O module
  DriveCommissioner commissioner(threeDrives(), CommissioningConfig{});
  double t = 0.0;
  run(commissioner, {&a, &b, &c}, t);
  EXPECT_TRUE(commissioner.finished());
  EXPECT_EQ(commissioner.error(),
            "node 2: device type 0x1000 = 0x00000191 is not a CiA 402 drive (low 16 bits 0x0192 expected)");
}

TEST(Commissioning, RefusesAnIdentityOtherThanConfigured) {
  TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
  CommissioningConfig config;
  config.expected = {{0x4B495749, 0x402}, {0x4B495749, 0x402}, {0x4B495749, 0x999}};
  DriveCommissioner commissioner(threeDrives(), config);
  double t = 0.0;
  run(commissioner, {&a, &b, &c}, t);
  EXPECT_EQ(commissioner.error(), "node 3: identity 0x1018:02 (product code) = 0x00000402, configured 0x00000999");
}

TEST(Commissioning, WaitsForABootingDriveThenRefusesAMissingOne) {
  TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
  CommissioningConfig config;
  config.boot_timeout_s = 3.0;
  DriveCommissioner late(threeDrives(), config);
  double t = 0.0;
  run(late, {&a, &b, &c}, t, 1.2);  // answers from 1.2 s on
  EXPECT_TRUE(late.ok()) << late.error();
  EXPECT_GT(t, 1.2);
  EXPECT_LT(t, 2.5);

  c.node_id = 9;  // node 3 is not on the bus
  DriveCommissioner missing(threeDrives(), config);
  t = 0.0;
  const double took = run(missing, {&a, &b, &c}, t);
  EXPECT_EQ(missing.error(),
            "node 3: no SDO answer within drive_boot_timeout_s 3 s (is it powered, at this node id, with an SDO server?)");
  EXPECT_GE(took, 3.0);
  EXPECT_LT(took, 3.0 + 2 * config.sdo_timeout_s + 0.01);
}

TEST(Commissioning, MissingOptionalObjectsAreAccepted) {
  TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
  a.objects.erase({0x1008, 0});
  a.objects.erase({0x1018, 4});
  DriveCommissioner commissioner(threeDrives(), CommissioningConfig{});
  double t = 0.0;
  run(commissioner, {&a, &b, &c}, t);
  ASSERT_TRUE(commissioner.ok()) << commissioner.error();
  EXPECT_EQ(commissioner.identity(0).device_name, "");
  EXPECT_EQ(commissioner.identity(0).serial, 0u);
  b.objects.erase({0x1018, 1});  // the vendor id is mandatory
  DriveCommissioner strict(threeDrives(), CommissioningConfig{});
  run(strict, {&a, &b, &c}, t);
  EXPECT_EQ(strict.error(), "node 2 0x1018:01: abort 0x06020000 (object does not exist in the object dictionary)");
}

TEST(Commissioning, KiwiProfileRefusesARemappedDriveWithOneLine) {
  TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
  c.setU32(0x1A00, 2, 0x606C0020);  // TPDO1 carries the 32-bit 0x606C
  CommissioningConfig config;
  config.force_budget = true;
  DriveCommissioner commissioner(threeDrives(), config);
  double t = 0.0;
  run(commissioner, {&a, &b, &c}, t);
  EXPECT_TRUE(commissioner.finished());
  EXPECT_EQ(commissioner.error(),
            "node 3: PDO mapping 0x1A00:02 = 0x606C0020, the kiwi default is 0x20040010 (drive_profile kiwi needs the "
            "default mapping; drive_profile cia402 maps the standard objects)");
  EXPECT_TRUE(commissioner.identity(1).pdos_configured);
  EXPECT_FALSE(commissioner.identity(2).pdos_configured);
  // RPDO3's mapping is read only with the force budget
  int rpdo3_reads = 0;
  for (const auto& f : a.requests) rpdo3_reads += f.data[0] == 0x40 && kiwi_co_get_u16(&f.data[1]) == 0x1602;
  EXPECT_EQ(rpdo3_reads, 4);  // count + 3 entries
  TestServer d = driveServer(1);
  d.objects.erase({0x1602, 0});
  config.force_budget = false;
  MasterConfig one;
  one.node_ids = {1};
  one.scaling.resize(1);
  DriveCommissioner no_budget(one, config);
  t = 0.0;
  run(no_budget, {&d}, t);
  EXPECT_TRUE(no_budget.ok()) << no_budget.error();
}

// kiwi profile: in Pre-operational 0x1801:02 = tpdo2_sync_divider (default 10) is written and
// read back, and the COB-IDs and transmission types of RPDO1 (RPDO3 with the force budget),
// TPDO1 and TPDO2 are read and must be the defaults.
TEST(Commissioning, KiwiProfileWritesTheTpdo2DividerAndChecksTheCommunicationObjects) {
  TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
  CommissioningConfig config;
  config.force_budget = true;
  MasterConfig master = threeDrives();
  EXPECT_EQ(master.tpdo2_sync_divider, 10);
  DriveCommissioner commissioner(master, config);
  double t = 0.0;
  run(commissioner, {&a, &b, &c}, t);
  ASSERT_TRUE(commissioner.ok()) << commissioner.error();
  for (TestServer* s : {&a, &b, &c}) {
    EXPECT_EQ((s->objects[std::make_pair(0x1801, 2)]), std::vector<std::uint8_t>{10});
    int uploads_1400 = 0, uploads_1402 = 0, uploads_1800 = 0, uploads_1801 = 0, downloads_1801 = 0;
    for (const auto& f : s->requests) {
      const int index = kiwi_co_get_u16(&f.data[1]);
      if (f.data[0] == 0x40) {
        uploads_1400 += index == 0x1400;
        uploads_1402 += index == 0x1402;
        uploads_1800 += index == 0x1800;
        uploads_1801 += index == 0x1801;
      } else if (f.data[0] == 0x2F && index == 0x1801 && f.data[3] == 2) {  // expedited, 1 byte
        ++downloads_1801;
        EXPECT_EQ(f.data[4], 10);
      }
    }
    EXPECT_EQ(uploads_1400, 2);  // sub 1 COB-ID, sub 2 transmission type
    EXPECT_EQ(uploads_1402, 2);
    EXPECT_EQ(uploads_1800, 2);
    EXPECT_EQ(uploads_1801, 2);  // sub 1, and sub 2 read back
    EXPECT_EQ(downloads_1801, 1);
  }
  master.tpdo2_sync_divider = 1;  // every SYNC, as the power-on default
  DriveCommissioner every_sync(master, config);
  run(every_sync, {&a, &b, &c}, t);
  ASSERT_TRUE(every_sync.ok()) << every_sync.error();
  EXPECT_EQ((b.objects[std::make_pair(0x1801, 2)]), std::vector<std::uint8_t>{1});
  master.tpdo2_sync_divider = 0;
  EXPECT_EQ(validate(master), "tpdo2_sync_divider: must be within 1..240 (CiA 301 transmission type) (got 0)");
  master.tpdo2_sync_divider = 241;
  EXPECT_EQ(validate(master), "tpdo2_sync_divider: must be within 1..240 (CiA 301 transmission type) (got 241)");
}

TEST(Commissioning, KiwiProfileRefusesOtherCobIdsOrTransmissionTypesWithOneLine) {
  {
    TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
    c.setU32(0x1800, 1, 0x193);  // TPDO1 moved to another identifier
    DriveCommissioner commissioner(threeDrives(), CommissioningConfig{});
    double t = 0.0;
    run(commissioner, {&a, &b, &c}, t);
    EXPECT_EQ(commissioner.error(), "node 3: PDO communication 0x1800:01 (COB-ID) = 0x00000193, drive_profile kiwi needs 0x00000183");
  }
  {
    TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
    a.setU32(0x1800, 2, 2, 1);  // TPDO1 on every 2nd SYNC: the limiter would miss feedback
    DriveCommissioner commissioner(threeDrives(), CommissioningConfig{});
    double t = 0.0;
    run(commissioner, {&a, &b, &c}, t);
    EXPECT_EQ(commissioner.error(), "node 1: PDO communication 0x1800:02 (transmission type) = 2, drive_profile kiwi needs 1");
  }
  {
    TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
    b.setU32(0x1400, 1, 0x80000202);  // RPDO1 not valid
    DriveCommissioner commissioner(threeDrives(), CommissioningConfig{});
    double t = 0.0;
    run(commissioner, {&a, &b, &c}, t);
    EXPECT_EQ(commissioner.error(), "node 2: PDO communication 0x1400:01 (COB-ID) = 0x80000202, drive_profile kiwi needs 0x00000202");
  }
  {
    TestServer a = driveServer(1), b = driveServer(2), c = driveServer(3);
    b.setU32(0x1801, 2, 7, 1);
    b.writable[{0x1801, 2}] = false;  // a drive that refuses the write
    DriveCommissioner commissioner(threeDrives(), CommissioningConfig{});
    double t = 0.0;
    run(commissioner, {&a, &b, &c}, t);
    EXPECT_EQ(commissioner.error(),
              "node 2 0x1801:02: abort 0x06010002 (attempt to write a read only object): the drive refuses TPDO2 "
              "transmission type 10 (feedback_tpdo2_divider)");
    EXPECT_TRUE(commissioner.identity(0).pdos_configured);
    EXPECT_FALSE(commissioner.identity(1).pdos_configured);
  }
}

TEST(Commissioning, ValidateNamesTheParameter) {
  CommissioningConfig c;
  c.heartbeat_period_ms = 200;
  EXPECT_EQ(validate(c, 3, 0.3),
            "drive_heartbeat_period_ms: 200 ms leaves less than two heartbeats within heartbeat_timeout_s (0.3 s)");
  c.heartbeat_period_ms = 5;
  EXPECT_EQ(validate(c, 3, 0.3), "drive_heartbeat_period_ms: must be within 10..5000 ms (got 5)");
  c.heartbeat_period_ms = 100;
  c.expected = {{1, 2}};
  EXPECT_EQ(validate(c, 3, 0.3), "drive_vendor_ids, drive_product_codes: one entry per wheel (3)");
  c.expected = {{1, 2}, {-1, -1}, {0x100000000ll, 2}};
  EXPECT_EQ(validate(c, 3, 0.3), "drive_vendor_ids[2]: must be -1 (not checked) or a 32-bit value (got 4294967296)");
}
