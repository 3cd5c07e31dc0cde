// diffbot base firmware for the Arduino Mega 2560 (the thesis's appendix program, defects fixed).
//
// - subscribes cmd_vel (geometry_msgs/Twist) and turns (v, w) into wheel rpm set-points:
//   rpm = v*60/(pi*D) -/+ w*L*60/(2*pi*D) (minus left, plus right), both scaled down together
//   when one exceeds MAX_RPM;
// - every LOOPTIME (100 ms) reads the encoder counts, computes the SIGNED rpm of each wheel
//   (left from the left encoder, right from the right one), runs one PID per wheel (the
//   thesis gains and incremental form, with a bounded integral and a signed command clamped
//   to [-255, 255] on both wheels), sets the direction lines and the 8-bit PWMs, and publishes
//   rpm (geometry_msgs/Vector3Stamped: x left rpm, y right rpm, z loop dt [s], stamp from the
//   host-synchronised clock) and rpm_setpoint (x, y: the set-points, z: 1 if the watchdog
//   stopped the motors);
// - stops the motors when no cmd_vel arrived for CMD_VEL_TIMEOUT_MS (500 ms).
// Nothing else may write to Serial: it carries the rosserial link.
#include "rosserial_client.h"

// --- robot (thesis §3.1–3.4) ---
const float WHEEL_DIAMETER = 0.1f;   // [m]
const float TRACK_WIDTH = 0.23f;     // [m]
const float GEAR_RATIO = 64.0f;
const float ENCODER_PPR = 12.0f;     // pulses per motor turn, one edge counted
const float MAX_RPM = 120.0f;
const float PI_F = 3.14159265f;

// --- pins: encoders per the thesis; motor driver (MC33886: one PWM + one direction line each) ---
const uint8_t ENC_LEFT_A = 19, ENC_LEFT_B = 25, ENC_RIGHT_A = 18, ENC_RIGHT_B = 23;
const uint8_t PWM_LEFT = 5, DIR_LEFT = 4, PWM_RIGHT = 6, DIR_RIGHT = 7;

// --- control ---
const unsigned long LOOPTIME = 100;          // [ms]
const unsigned long CMD_VEL_TIMEOUT_MS = 500;
const float KP = 1.46f, KI = 0.05f, KD = 0.02f;
const float INTEGRAL_LIMIT = 40.0f;          // [PWM counts]

struct WheelPid {
  float command, integral, last_error;
};

volatile long count_left = 0, count_right = 0;
long last_count_left = 0, last_count_right = 0;
float setpoint_left = 0, setpoint_right = 0;
float rpm_left = 0, rpm_right = 0;
WheelPid pid_left = {0, 0, 0}, pid_right = {0, 0, 0};
unsigned long last_loop = 0, last_cmd = 0;
bool have_cmd = false, watchdog_stopped = true;

void onCmdVel(const uint8_t* payload, uint16_t length);

static int hwRead() { return Serial.read(); }
static void hwWrite(const uint8_t* data, uint16_t n) { Serial.write(data, n); }
static unsigned long hwMillis() { return millis(); }

const rs::Hardware HARDWARE = {hwRead, hwWrite, hwMillis};
const rs::Topic PUBLISHERS[] = {
    {"rpm", "geometry_msgs/Vector3Stamped", RS_MD5_VECTOR3_STAMPED, 0},
    {"rpm_setpoint", "geometry_msgs/Vector3Stamped", RS_MD5_VECTOR3_STAMPED, 0},
};
const rs::Topic SUBSCRIBERS[] = {
    {"cmd_vel", "geometry_msgs/Twist", RS_MD5_TWIST, onCmdVel},
};
rs::Link link(HARDWARE, PUBLISHERS, 2, SUBSCRIBERS, 1);

void onCmdVel(const uint8_t* payload, uint16_t length) {
  if (length != 48) return;                     // Twist: 6 x float64
  float v = rs::getFloat64(payload);            // linear.x
  float w = rs::getFloat64(payload + 40);       // angular.z
  float forward = v * 60.0f / (PI_F * WHEEL_DIAMETER);
  float turn = w * TRACK_WIDTH * 60.0f / (2.0f * PI_F * WHEEL_DIAMETER);
  float left = forward - turn, right = forward + turn;
  if (isnan(left) || isnan(right) || isinf(left) || isinf(right)) left = right = 0.0f;
  float biggest = max(fabs(left), fabs(right));
  if (biggest > MAX_RPM) {
    left *= MAX_RPM / biggest;
    right *= MAX_RPM / biggest;
  }
  setpoint_left = left;
  setpoint_right = right;
  last_cmd = millis();
  have_cmd = true;
  watchdog_stopped = false;
}

void readEncoderLeft() {
  if (digitalRead(ENC_LEFT_B) == LOW) count_left++; else count_left--;
}

void readEncoderRight() {
  if (digitalRead(ENC_RIGHT_B) == LOW) count_right++; else count_right--;
}

static int pidUpdate(WheelPid& pid, float setpoint, float actual) {
  if (setpoint == 0.0f) {                       // stop: no duty, no wind-up
    pid.command = pid.integral = pid.last_error = 0.0f;
    return 0;
  }
  float error = setpoint - actual;
  pid.integral += KI * (error + pid.last_error);
  pid.integral = constrain(pid.integral, -INTEGRAL_LIMIT, INTEGRAL_LIMIT);
  float step = KP * error + KD * (error - pid.last_error) + pid.integral;
  pid.command = constrain(pid.command + step, -255.0f, 255.0f);
  pid.last_error = error;
  return (int)pid.command;
}

static void drive(uint8_t pwm_pin, uint8_t dir_pin, int command) {
  digitalWrite(dir_pin, command >= 0 ? HIGH : LOW);
  analogWrite(pwm_pin, constrain(abs(command), 0, 255));
}

static void publishVector3Stamped(uint8_t slot, float x, float y, float z) {
  uint8_t buf[40];
  rs::Time t = link.now();
  rs::putU32(buf, 0);                           // seq (the host does not use it)
  rs::putU32(buf + 4, t.sec);
  rs::putU32(buf + 8, t.nsec);
  rs::putU32(buf + 12, 0);                      // frame_id ""
  rs::putFloat64(buf + 16, x);
  rs::putFloat64(buf + 24, y);
  rs::putFloat64(buf + 32, z);
  link.publish(slot, buf, sizeof(buf));
}

void controlLoop(unsigned long now) {
  unsigned long dt_ms = now - last_loop;
  last_loop = now;
  if (have_cmd && now - last_cmd > CMD_VEL_TIMEOUT_MS) {
    setpoint_left = setpoint_right = 0.0f;      // watchdog: stop the motors
    have_cmd = false;
    watchdog_stopped = true;
  }
  noInterrupts();
  long left = count_left, right = count_right;
  interrupts();
  float dt = dt_ms / 1000.0f;
  float per_turn = GEAR_RATIO * ENCODER_PPR;
  rpm_left = dt > 0 ? (left - last_count_left) / per_turn / dt * 60.0f : 0.0f;
  rpm_right = dt > 0 ? (right - last_count_right) / per_turn / dt * 60.0f : 0.0f;
  last_count_left = left;
  last_count_right = right;
  drive(PWM_LEFT, DIR_LEFT, pidUpdate(pid_left, setpoint_left, rpm_left));
  drive(PWM_RIGHT, DIR_RIGHT, pidUpdate(pid_right, setpoint_right, rpm_right));
  publishVector3Stamped(0, rpm_left, rpm_right, dt);
  publishVector3Stamped(1, setpoint_left, setpoint_right, watchdog_stopped ? 1.0f : 0.0f);
}

void setup() {
  Serial.begin(57600);
  pinMode(PWM_LEFT, OUTPUT);
  pinMode(DIR_LEFT, OUTPUT);
  pinMode(PWM_RIGHT, OUTPUT);
  pinMode(DIR_RIGHT, OUTPUT);
  drive(PWM_LEFT, DIR_LEFT, 0);
  drive(PWM_RIGHT, DIR_RIGHT, 0);
  pinMode(ENC_LEFT_A, INPUT_PULLUP);
  pinMode(ENC_LEFT_B, INPUT_PULLUP);
  pinMode(ENC_RIGHT_A, INPUT_PULLUP);
  pinMode(ENC_RIGHT_B, INPUT_PULLUP);
  attachInterrupt(digitalPinToInterrupt(ENC_LEFT_A), readEncoderLeft, FALLING);
  attachInterrupt(digitalPinToInterrupt(ENC_RIGHT_A), readEncoderRight, FALLING);
  last_loop = millis();
}

void loop() {
  link.spinOnce();
  unsigned long now = millis();
  if (now - last_loop >= LOOPTIME) controlLoop(now);
}
