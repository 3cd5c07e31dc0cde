// Implementation of rosserial_client.h (see there for the behaviour).
#include "rosserial_client.h"

#include <string.h>

namespace rs {

void putU32(uint8_t* p, uint32_t v) {
  p[0] = v & 0xFF;
  p[1] = (v >> 8) & 0xFF;
  p[2] = (v >> 16) & 0xFF;
  p[3] = (v >> 24) & 0xFF;
}

uint32_t getU32(const uint8_t* p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

// IEEE 754 single -> double bit pattern (the AVR's double is 32-bit).
void putFloat64(uint8_t* p, float f) {
  uint32_t v;
  memcpy(&v, &f, 4);
  uint32_t sign = v >> 31;
  int16_t exp = (v >> 23) & 0xFF;
  uint32_t mant = v & 0x7FFFFFUL;
  uint32_t hi, lo;
  if (exp == 0) {                      // zero (denormals flushed to zero)
    hi = sign << 31;
    lo = 0;
  } else if (exp == 0xFF) {            // inf / nan
    hi = (sign << 31) | (0x7FFUL << 20) | (mant >> 3);
    lo = mant << 29;
  } else {
    uint32_t e64 = (uint32_t)(exp - 127 + 1023);
    hi = (sign << 31) | (e64 << 20) | (mant >> 3);
    lo = mant << 29;
  }
  putU32(p, lo);
  putU32(p + 4, hi);
}

float getFloat64(const uint8_t* p) {
  uint32_t lo = getU32(p);
  uint32_t hi = getU32(p + 4);
  uint32_t sign = hi >> 31;
  int16_t e64 = (hi >> 20) & 0x7FF;
  uint32_t mant = ((hi & 0xFFFFFUL) << 3) | (lo >> 29);
  uint32_t v;
  if (e64 == 0) {
    v = sign << 31;
  } else if (e64 == 0x7FF) {
    v = (sign << 31) | (0xFFUL << 23) | (mant ? (mant | 1) : 0);
  } else {
    int16_t e = e64 - 1023 + 127;
    if (e >= 0xFF) {
      v = (sign << 31) | (0xFFUL << 23);           // overflow -> inf
    } else if (e <= 0) {
      v = sign << 31;                             // underflow -> 0
    } else {
      v = (sign << 31) | ((uint32_t)e << 23) | mant;
    }
  }
  float f;
  memcpy(&f, &v, 4);
  return f;
}

uint16_t putString(uint8_t* p, const char* s) {
  uint16_t n = strlen(s);
  putU32(p, n);
  memcpy(p + 4, s, n);
  return n + 4;
}

Link::Link(const Hardware& hw, const Topic* publishers, uint8_t n_publishers,
           const Topic* subscribers, uint8_t n_subscribers)
    : hw_(hw), pubs_(publishers), n_pubs_(n_publishers), subs_(subscribers),
      n_subs_(n_subscribers), configured_(false), state_(WAIT_SYNC), length_(0), id_(0),
      index_(0), sum_(0), frame_start_(0), last_sync_request_(0), last_sync_reply_(0),
      time_requested_at_(0), offset_sec_(0), offset_msec_(0) {}

bool Link::sendFrame(uint16_t id, const uint8_t* payload, uint16_t length) {
  if ((uint32_t)length + RS_FRAME_OVERHEAD > RS_OUTPUT_SIZE) return false;
  uint8_t* f = out_;
  f[0] = RS_SYNC_FLAG;
  f[1] = RS_PROTOCOL_VERSION;
  f[2] = length & 0xFF;
  f[3] = length >> 8;
  f[4] = 255 - ((f[2] + f[3]) & 0xFF);
  f[5] = id & 0xFF;
  f[6] = id >> 8;
  uint8_t sum = f[5] + f[6];
  if (payload != f + RS_HEADER_SIZE) memmove(f + RS_HEADER_SIZE, payload, length);
  for (uint16_t i = 0; i < length; ++i) sum += f[RS_HEADER_SIZE + i];
  f[RS_HEADER_SIZE + length] = 255 - sum;
  hw_.write(f, length + RS_FRAME_OVERHEAD);
  return true;
}

bool Link::publish(uint8_t slot, const uint8_t* payload, uint16_t length) {
  if (!configured_ || slot >= n_pubs_) return false;
  if ((uint32_t)length + RS_FRAME_OVERHEAD > RS_OUTPUT_SIZE) {
    log(RS_LOG_ERROR, "Message from device dropped: message larger than buffer.");
    return false;
  }
  return sendFrame(publisherId(slot), payload, length);
}

void Link::log(uint8_t level, const char* msg) {
  uint8_t* p = out_ + RS_HEADER_SIZE;
  uint16_t n = strlen(msg);
  if (n > RS_OUTPUT_SIZE - RS_FRAME_OVERHEAD - 5) n = RS_OUTPUT_SIZE - RS_FRAME_OVERHEAD - 5;
  p[0] = level;
  putU32(p + 1, n);
  memcpy(p + 5, msg, n);
  sendFrame(RS_ID_LOG, p, n + 5);
}

void Link::requestTime() {
  uint8_t* p = out_ + RS_HEADER_SIZE;
  memset(p, 0, 8);
  time_requested_at_ = hw_.millis();
  last_sync_request_ = time_requested_at_;
  sendFrame(RS_ID_TIME, p, 8);
}

void Link::sendTopicInfo(uint16_t info_id, uint16_t topic_id, const Topic& t, int32_t buffer) {
  uint8_t* p = out_ + RS_HEADER_SIZE;
  uint16_t n = 0;
  p[n++] = topic_id & 0xFF;
  p[n++] = topic_id >> 8;
  n += putString(p + n, t.name);
  n += putString(p + n, t.type);
  n += putString(p + n, t.md5);
  putU32(p + n, (uint32_t)buffer);
  n += 4;
  sendFrame(info_id, p, n);
}

void Link::negotiate() {
  requestTime();
  for (uint8_t i = 0; i < n_pubs_; ++i)
    sendTopicInfo(RS_ID_PUBLISHER, publisherId(i), pubs_[i], RS_OUTPUT_SIZE);
  for (uint8_t i = 0; i < n_subs_; ++i)
    sendTopicInfo(RS_ID_SUBSCRIBER, subscriberId(i), subs_[i], RS_INPUT_SIZE);
  configured_ = true;
  last_sync_reply_ = hw_.millis();
}

Time Link::now() {
  unsigned long ms = hw_.millis() + offset_msec_;
  Time t;
  t.sec = offset_sec_ + ms / 1000;
  t.nsec = (ms % 1000) * 1000000UL;
  return t;
}

void Link::handleFrame() {
  if (id_ == RS_ID_PUBLISHER) {
    negotiate();
  } else if (id_ == RS_ID_TIME) {
    if (length_ != 8) return;
    unsigned long t = hw_.millis();
    uint32_t sec = getU32(in_);
    uint32_t msec = getU32(in_ + 4) / 1000000UL;
    // host time when the reply arrives ~ stamp + half the round trip
    unsigned long host_ms_now = msec + (t - time_requested_at_) / 2;
    // offset = host time - device millis, kept as seconds + milliseconds
    uint32_t total_sec = sec + host_ms_now / 1000;
    uint32_t total_ms = host_ms_now % 1000;
    uint32_t dev_sec = t / 1000, dev_ms = t % 1000;
    if (total_ms < dev_ms) {
      total_ms += 1000;
      total_sec -= 1;
    }
    offset_sec_ = total_sec - dev_sec;
    offset_msec_ = total_ms - dev_ms;
    last_sync_reply_ = t;
  } else if (id_ == RS_ID_TX_STOP) {
    configured_ = false;
  } else if (id_ >= RS_FIRST_USER_ID && id_ < (uint16_t)(RS_FIRST_USER_ID + n_subs_)) {
    const Topic& t = subs_[id_ - RS_FIRST_USER_ID];
    if (t.callback) t.callback(in_, length_);
  }
  // parameter responses and unknown ids are ignored
}

void Link::spinOnce() {
  unsigned long t = hw_.millis();
  if (state_ != WAIT_SYNC && t - frame_start_ > RS_FRAME_TIMEOUT_MS) state_ = WAIT_SYNC;
  if (configured_ && t - last_sync_reply_ > RS_SYNC_TIMEOUT_MS) configured_ = false;
  if (configured_ && t - last_sync_request_ > RS_SYNC_INTERVAL_MS) requestTime();
  for (;;) {
    int c = hw_.read();
    if (c < 0) return;
    uint8_t b = (uint8_t)c;
    switch (state_) {
      case WAIT_SYNC:
        if (b == RS_SYNC_FLAG) {
          state_ = WAIT_VERSION;
          frame_start_ = hw_.millis();
        }
        break;
      case WAIT_VERSION:
        if (b == RS_PROTOCOL_VERSION) {
          state_ = LEN_LO;
        } else if (b == RS_SYNC_FLAG) {
          frame_start_ = hw_.millis();   // a stray 0xFF: this one may start the frame
        } else {
          state_ = WAIT_SYNC;
          if (!configured_) requestTime();  // lets an old host see a packet and complain
        }
        break;
      case LEN_LO:
        length_ = b;
        sum_ = b;
        state_ = LEN_HI;
        break;
      case LEN_HI:
        length_ |= (uint16_t)b << 8;
        sum_ += b;
        state_ = LEN_CHK;
        break;
      case LEN_CHK:
        sum_ += b;
        // bad length checksum or longer than our buffer: drop the frame
        state_ = (sum_ == 0xFF && length_ <= RS_INPUT_SIZE) ? ID_LO : WAIT_SYNC;
        break;
      case ID_LO:
        id_ = b;
        sum_ = b;
        state_ = ID_HI;
        break;
      case ID_HI:
        id_ |= (uint16_t)b << 8;
        sum_ += b;
        index_ = 0;
        state_ = length_ ? PAYLOAD : BODY_CHK;
        break;
      case PAYLOAD:
        in_[index_++] = b;
        sum_ += b;
        if (index_ >= length_) state_ = BODY_CHK;
        break;
      case BODY_CHK:
        sum_ += b;
        state_ = WAIT_SYNC;
        if (sum_ == 0xFF) handleFrame();
        break;
    }
  }
}

}  // namespace rs
