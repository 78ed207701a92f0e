/* The SCARA serial protocol: CRC, encoder, streaming parser (see scara_protocol.h). */
#include "scara_protocol.h"

#include <string.h>

uint16_t sp_crc16(const uint8_t *data, uint16_t length, uint16_t crc)
{
    for (uint16_t i = 0; i < length; ++i) {
        crc ^= (uint16_t)data[i] << 8;
        for (uint8_t bit = 0; bit < 8; ++bit)
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
    }
    return crc;
}

void sp_put_u16(uint8_t *out, uint16_t value)
{
    out[0] = (uint8_t)value;
    out[1] = (uint8_t)(value >> 8);
}

void sp_put_u32(uint8_t *out, uint32_t value)
{
    for (uint8_t i = 0; i < 4; ++i)
        out[i] = (uint8_t)(value >> (8 * i));
}

void sp_put_f32(uint8_t *out, float value)
{
    uint32_t bits;
    memcpy(&bits, &value, sizeof bits);
    sp_put_u32(out, bits);
}

uint16_t sp_get_u16(const uint8_t *in)
{
    return (uint16_t)(in[0] | ((uint16_t)in[1] << 8));
}

uint32_t sp_get_u32(const uint8_t *in)
{
    return (uint32_t)in[0] | ((uint32_t)in[1] << 8) | ((uint32_t)in[2] << 16) | ((uint32_t)in[3] << 24);
}

float sp_get_f32(const uint8_t *in)
{
    uint32_t bits = sp_get_u32(in);
    float value;
    memcpy(&value, &bits, sizeof value);
    return value;
}

uint16_t sp_encode(uint8_t type, uint16_t sequence, const uint8_t *payload, uint16_t length, uint8_t *out)
{
    if (length > SP_MAX_PAYLOAD)
        return 0;
    out[0] = SP_SYNC0;
    out[1] = SP_SYNC1;
    out[2] = SP_VERSION;
    out[3] = type;
    sp_put_u16(out + 4, sequence);
    sp_put_u16(out + 6, length);
    if (length)
        memcpy(out + SP_HEADER, payload, length);
    sp_put_u16(out + SP_HEADER + length, sp_crc16(out + 2, (uint16_t)(SP_HEADER - 2 + length), 0xFFFFu));
    return (uint16_t)(SP_HEADER + length + 2);
}

void sp_parser_init(sp_parser *parser)
{
    memset(parser, 0, sizeof *parser);
}

static void drop(sp_parser *parser, uint16_t count)
{
    memmove(parser->buffer, parser->buffer + count, parser->length - count);
    parser->length = (uint16_t)(parser->length - count);
    parser->dropped_bytes += count;
}

/* Checks the buffered bytes: 1 = a whole frame at the start, 0 = need more bytes; bad bytes are dropped. */
static int scan(sp_parser *parser, sp_frame *frame)
{
    for (;;) {
        if (parser->length == 0)
            return 0;
        if (parser->buffer[0] != SP_SYNC0) {
            drop(parser, 1);
            continue;
        }
        if (parser->length < 2)
            return 0;
        if (parser->buffer[1] != SP_SYNC1) {
            drop(parser, 1);
            continue;
        }
        if (parser->length < SP_HEADER)
            return 0;
        uint16_t length = sp_get_u16(parser->buffer + 6);
        if (parser->buffer[2] != SP_VERSION || length > SP_MAX_PAYLOAD) {
            parser->bad_headers++;
            drop(parser, 1);
            continue;
        }
        uint16_t end = (uint16_t)(SP_HEADER + length + 2);
        if (parser->length < end)
            return 0;
        uint16_t received = sp_get_u16(parser->buffer + SP_HEADER + length);
        if (received != sp_crc16(parser->buffer + 2, (uint16_t)(SP_HEADER - 2 + length), 0xFFFFu)) {
            parser->crc_errors++;
            drop(parser, 1);
            continue;
        }
        frame->type = parser->buffer[3];
        frame->sequence = sp_get_u16(parser->buffer + 4);
        frame->length = length;
        frame->payload = parser->buffer + SP_HEADER;
        parser->frames++;
        return 1;
    }
}

int sp_parser_feed(sp_parser *parser, uint8_t byte, sp_frame *frame)
{
    if (parser->handed_out) {
        memmove(parser->buffer, parser->buffer + parser->handed_out, parser->length - parser->handed_out);
        parser->length = (uint16_t)(parser->length - parser->handed_out);
        parser->handed_out = 0;
    }
    if (parser->length == SP_MAX_FRAME)
        drop(parser, 1);
    parser->buffer[parser->length++] = byte;
    if (!scan(parser, frame))
        return 0;
    parser->handed_out = (uint16_t)(SP_HEADER + frame->length + 2);
    return 1;
}
