// rosserial wire protocol, revision 1 (version byte 0xFE): the constants of our client.
// The same values live in src/diffbot_base/src/diffbot_base/protocol.py; the pytest
// test_firmware_constants.py checks that both agree (edit them together).
#ifndef DIFFBOT_ROSSERIAL_PROTOCOL_H
#define DIFFBOT_ROSSERIAL_PROTOCOL_H

#define RS_SYNC_FLAG 0xFF
#define RS_PROTOCOL_VERSION 0xFE
#define RS_HEADER_SIZE 7
#define RS_FRAME_OVERHEAD 8

// reserved topic ids (rosserial_msgs/TopicInfo)
#define RS_ID_PUBLISHER 0
#define RS_ID_SUBSCRIBER 1
#define RS_ID_SERVICE_SERVER 2
#define RS_ID_SERVICE_CLIENT 4
#define RS_ID_PARAMETER_REQUEST 6
#define RS_ID_LOG 7
#define RS_ID_TIME 10
#define RS_ID_TX_STOP 11
#define RS_FIRST_USER_ID 100

// rosserial_msgs/Log levels
#define RS_LOG_DEBUG 0
#define RS_LOG_INFO 1
#define RS_LOG_WARN 2
#define RS_LOG_ERROR 3
#define RS_LOG_FATAL 4

// Arduino Mega sizes (ros_lib's defaults, so the topic ids match: subscribers 100.., publishers 125..)
#define RS_MAX_SUBSCRIBERS 25
#define RS_MAX_PUBLISHERS 25
#define RS_INPUT_SIZE 512
#define RS_OUTPUT_SIZE 512

// device timing [ms]
#define RS_FRAME_TIMEOUT_MS 20
#define RS_SYNC_INTERVAL_MS 2500
#define RS_SYNC_TIMEOUT_MS 11000

// md5sums of the message types the firmware uses (genpy agrees)
#define RS_MD5_TWIST "9f195f881246fdfa2798d1d3eebca84a"
#define RS_MD5_VECTOR3_STAMPED "7b324c7325e683bf02a9b14b01090ec7"

#endif
