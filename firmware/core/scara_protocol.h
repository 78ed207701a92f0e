/*
 * The SCARA serial protocol, version 1 (docs/serial_protocol.md): CRC-16/CCITT-FALSE, frame encoder and a
 * streaming parser that hands out only frames whose version, length and CRC are right. Portable C99: no
 * AVR header, no allocation.
 */
#ifndef SCARA_PROTOCOL_H
#define SCARA_PROTOCOL_H

#include <stdint.h>

#define SP_SYNC0 0xA5u
#define SP_SYNC1 0x5Au
#define SP_VERSION 1u
#define SP_HEADER 8u
#define SP_MAX_PAYLOAD 64u
#define SP_MAX_FRAME (SP_HEADER + SP_MAX_PAYLOAD + 2u)

enum sp_type {
    SP_HELLO = 0x01, SP_HELLO_ACK = 0x02, SP_HEARTBEAT = 0x03,
    SP_JOINT_VELOCITY = 0x10, SP_JOINT_STATE = 0x11,
    SP_ESTOP = 0x20, SP_GRIPPER = 0x21, SP_HOME = 0x22,
    SP_ERROR = 0x30
};

enum sp_flag {
    SP_FLAG_ESTOP = 1u, SP_FLAG_HEARTBEAT_LOST = 2u, SP_FLAG_SUCTION = 4u, SP_FLAG_PART_HELD = 8u,
    SP_FLAG_AT_LIMIT = 16u, SP_FLAG_HOMING = 32u, SP_FLAG_HOMED = 64u
};

typedef struct {
    uint8_t type;
    uint16_t sequence;
    uint16_t length;
    const uint8_t *payload;
} sp_frame;

typedef struct {
    uint8_t buffer[SP_MAX_FRAME];
    uint16_t length;
    uint16_t handed_out; /* bytes of the frame the last call returned, removed on the next call */
    uint32_t frames, crc_errors, bad_headers, dropped_bytes;
} sp_parser;

uint16_t sp_crc16(const uint8_t *data, uint16_t length, uint16_t crc);
/* Writes a complete frame into out (at least SP_MAX_FRAME bytes); returns its length, 0 if too long. */
uint16_t sp_encode(uint8_t type, uint16_t sequence, const uint8_t *payload, uint16_t length, uint8_t *out);
void sp_parser_init(sp_parser *parser);
/*
 * Feeds one byte. Returns 1 and fills frame when the byte completes a checked frame; frame->payload points
 * into the parser's buffer and is valid until the next call.
 */
int sp_parser_feed(sp_parser *parser, uint8_t byte, sp_frame *frame);

/* Little-endian field access. */
void sp_put_u16(uint8_t *out, uint16_t value);
void sp_put_u32(uint8_t *out, uint32_t value);
void sp_put_f32(uint8_t *out, float value);
uint16_t sp_get_u16(const uint8_t *in);
uint32_t sp_get_u32(const uint8_t *in);
float sp_get_f32(const uint8_t *in);

#endif
