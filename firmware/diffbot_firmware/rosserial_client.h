// A small rosserial client (device side, protocol rev 1) for the diffbot firmware.
// Written for this project from the protocol description (docs/hardware.md); not ros_lib.
// What it does, as ros_lib's NodeHandle does on the wire:
//  - answers request-topics (id 0) with a time request, then one TopicInfo per publisher (id 0)
//    and per subscriber (id 1), then counts as configured;
//  - asks the host for the time every 2.5 s while configured, keeps an offset so that now()
//    is host time (adding half the round trip, not all of it), unconfigures after 11 s
//    without an answer, and on tx-stop (id 11);
//  - publishes user messages only while configured; drops (and logs) what does not fit;
//  - hands subscriber frames to their callbacks;
//  - unlike ros_lib it bounds-checks incoming frames (length > RS_INPUT_SIZE is dropped) and
//    ignores ids it never announced.
#ifndef DIFFBOT_ROSSERIAL_CLIENT_H
#define DIFFBOT_ROSSERIAL_CLIENT_H

#include <stdint.h>
#include "rosserial_protocol.h"

namespace rs {

typedef void (*Callback)(const uint8_t* payload, uint16_t length);

struct Topic {
  const char* name;
  const char* type;
  const char* md5;
  Callback callback;   // subscribers only
};

struct Time {
  uint32_t sec;
  uint32_t nsec;
};

// Byte I/O supplied by the sketch (UART0 on the Mega).
struct Hardware {
  int (*read)();                                   // next byte or -1
  void (*write)(const uint8_t* data, uint16_t n);  // blocking write
  unsigned long (*millis)();
};

class Link {
 public:
  Link(const Hardware& hw, const Topic* publishers, uint8_t n_publishers,
       const Topic* subscribers, uint8_t n_subscribers);

  // Read what the host sent and do the periodic duties; call it often (every loop()).
  void spinOnce();
  bool configured() const { return configured_; }
  // Publisher slot i (0-based, declaration order). false: not configured or too large.
  bool publish(uint8_t slot, const uint8_t* payload, uint16_t length);
  Time now();
  void log(uint8_t level, const char* msg);
  uint16_t publisherId(uint8_t slot) const { return RS_FIRST_USER_ID + RS_MAX_SUBSCRIBERS + slot; }
  uint16_t subscriberId(uint8_t slot) const { return RS_FIRST_USER_ID + slot; }

 private:
  enum State { WAIT_SYNC, WAIT_VERSION, LEN_LO, LEN_HI, LEN_CHK, ID_LO, ID_HI, PAYLOAD, BODY_CHK };
  bool sendFrame(uint16_t id, const uint8_t* payload, uint16_t length);
  void handleFrame();
  void negotiate();
  void requestTime();
  void sendTopicInfo(uint16_t info_id, uint16_t topic_id, const Topic& t, int32_t buffer);

  Hardware hw_;
  const Topic* pubs_;
  uint8_t n_pubs_;
  const Topic* subs_;
  uint8_t n_subs_;
  bool configured_;
  State state_;
  uint16_t length_;
  uint16_t id_;
  uint16_t index_;
  uint8_t sum_;
  unsigned long frame_start_;
  unsigned long last_sync_request_;
  unsigned long last_sync_reply_;
  unsigned long time_requested_at_;
  uint32_t offset_sec_;           // host time at device millis() = 0
  uint32_t offset_msec_;
  uint8_t in_[RS_INPUT_SIZE];
  uint8_t out_[RS_OUTPUT_SIZE];
};

// ROS 1 serialization helpers (little-endian). float64 fields are held as float on the AVR.
void putU32(uint8_t* p, uint32_t v);
uint32_t getU32(const uint8_t* p);
void putFloat64(uint8_t* p, float f);
float getFloat64(const uint8_t* p);
uint16_t putString(uint8_t* p, const char* s);

}  // namespace rs

#endif
