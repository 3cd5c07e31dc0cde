// Host-side (g++) harness for firmware/diffbot_firmware/rosserial_client.cpp, driven by
// src/diffbot_base/test/test_firmware_client.py.
//
// stdin: records { uint32 ms, uint16 n, n bytes } (little-endian): bytes the host sends, due at ms.
// argv[1]: number of milliseconds to simulate. Every ms: due bytes become readable, spinOnce()
// runs, and while configured the device publishes slot 0 (rpm, 40 bytes) every 100 ms.
// stdout: everything the device wrote. stderr: one line per subscriber callback,
// "cb <ms> <hex payload>", and "float <in> <8 hex bytes> <back>" lines for the float64 codec.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <vector>

#include "rosserial_client.h"

static std::vector<unsigned char> pending;   // readable now
static size_t pending_pos = 0;
static unsigned long now_ms = 0;

static int hwRead() {
  if (pending_pos < pending.size()) return pending[pending_pos++];
  return -1;
}
static void hwWrite(const uint8_t* data, uint16_t n) { fwrite(data, 1, n, stdout); }
static unsigned long hwMillis() { return now_ms; }

static void onCmd(const uint8_t* payload, uint16_t length) {
  fprintf(stderr, "cb %lu ", now_ms);
  for (uint16_t i = 0; i < length; ++i) fprintf(stderr, "%02x", payload[i]);
  fprintf(stderr, "\n");
}

int main(int argc, char** argv) {
  unsigned long duration = argc > 1 ? strtoul(argv[1], 0, 10) : 1000;
  struct Rec { unsigned long ms; std::vector<unsigned char> data; };
  std::vector<Rec> recs;
  unsigned char hdr[6];
  while (fread(hdr, 1, 6, stdin) == 6) {
    Rec r;
    r.ms = hdr[0] | (hdr[1] << 8) | (hdr[2] << 16) | ((unsigned long)hdr[3] << 24);
    unsigned n = hdr[4] | (hdr[5] << 8);
    r.data.resize(n);
    if (n && fread(&r.data[0], 1, n, stdin) != n) return 3;
    recs.push_back(r);
  }
  const float samples[] = {0.0f, -0.0f, 1.0f, -2.5f, 3.14159265f, 1e-30f, 3e38f, 14.84375f};
  for (float f : samples) {
    uint8_t b[8];
    rs::putFloat64(b, f);
    fprintf(stderr, "float %.9g ", f);
    for (int i = 0; i < 8; ++i) fprintf(stderr, "%02x", b[i]);
    fprintf(stderr, " %.9g\n", rs::getFloat64(b));
  }
  rs::Hardware hw = {hwRead, hwWrite, hwMillis};
  rs::Topic pubs[] = {{"rpm", "geometry_msgs/Vector3Stamped", RS_MD5_VECTOR3_STAMPED, 0}};
  rs::Topic subs[] = {{"cmd_vel", "geometry_msgs/Twist", RS_MD5_TWIST, onCmd}};
  rs::Link link(hw, pubs, 1, subs, 1);
  size_t next = 0;
  for (now_ms = 0; now_ms <= duration; ++now_ms) {
    while (next < recs.size() && recs[next].ms <= now_ms) {
      pending.insert(pending.end(), recs[next].data.begin(), recs[next].data.end());
      ++next;
    }
    link.spinOnce();
    if (now_ms % 100 == 0 && link.configured()) {
      uint8_t buf[40];
      rs::Time t = link.now();
      rs::putU32(buf, 0);
      rs::putU32(buf + 4, t.sec);
      rs::putU32(buf + 8, t.nsec);
      rs::putU32(buf + 12, 0);
      rs::putFloat64(buf + 16, 1.5f);
      rs::putFloat64(buf + 24, -2.25f);
      rs::putFloat64(buf + 32, 0.1f);
      link.publish(0, buf, sizeof(buf));
    }
  }
  fflush(stdout);
  return 0;
}
