/*
 * Tests of the portable core, built with the host compiler (make test). Each CHECK counts; the last line is
 * "N passed, N failed" and the exit code is non-zero when a check failed.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "scara_core.h"

static int passed, failed;
#define CHECK(condition)                                                                  \
    do {                                                                                  \
        if (condition) {                                                                  \
            passed++;                                                                     \
        } else {                                                                          \
            failed++;                                                                     \
            printf("FAILED %s:%d: %s\n", __FILE__, __LINE__, #condition);                 \
        }                                                                                 \
    } while (0)

/* What the core sent, decoded. */
typedef struct {
    sp_parser parser;
    int count[256];
    uint8_t last_payload[256][SP_MAX_PAYLOAD];
    uint16_t last_length[256];
} host_t;

static void host_write(void *context, const uint8_t *bytes, uint16_t length)
{
    host_t *host = context;
    sp_frame frame;
    for (uint16_t i = 0; i < length; ++i)
        if (sp_parser_feed(&host->parser, bytes[i], &frame)) {
            host->count[frame.type]++;
            memcpy(host->last_payload[frame.type], frame.payload, frame.length);
            host->last_length[frame.type] = frame.length;
        }
}

static sc_core core;
static host_t host;
static uint32_t now_us;
static const float SPU[SCARA_JOINTS] = SCARA_STEPS_PER_UNIT;
static const float UPPER[SCARA_JOINTS] = SCARA_UPPER_LIMIT;
static const float SWITCH[SCARA_JOINTS] = SCARA_SWITCH_POSITION;

static void start(const float position[SCARA_JOINTS])
{
    int32_t steps[SCARA_JOINTS];
    for (int j = 0; j < SCARA_JOINTS; ++j)
        steps[j] = (int32_t)lroundf(position[j] * SPU[j]);
    memset(&host, 0, sizeof host);
    sp_parser_init(&host.parser);
    now_us = 0;
    sc_init(&core, steps, host_write, &host);
}

static void send(uint8_t type, const uint8_t *payload, uint16_t length)
{
    uint8_t frame[SP_MAX_FRAME];
    uint16_t size = sp_encode(type, 7, payload, length, frame);
    for (uint16_t i = 0; i < size; ++i)
        sc_receive(&core, frame[i], now_us);
}

static void send_velocity(float a, float b, float c, float d)
{
    uint8_t payload[16];
    float values[4] = {a, b, c, d};
    for (int j = 0; j < 4; ++j)
        sp_put_f32(payload + 4 * j, values[j]);
    send(SP_JOINT_VELOCITY, payload, 16);
}

/* The mechanism of the harness in miniature: true positions from the step pulses, switches at SWITCH. */
static int32_t truth[SCARA_JOINTS];

static sc_inputs inputs_now(void)
{
    sc_inputs inputs = {0, 0};
    for (int j = 0; j < SCARA_JOINTS; ++j)
        if (truth[j] <= (int32_t)lroundf(SWITCH[j] * SPU[j]))
            inputs.switches |= (uint8_t)(1u << j);
    return inputs;
}

/* Runs the core for ms milliseconds; keep_alive sends a HEARTBEAT every 100 ms. */
static void run(int ms, int keep_alive)
{
    for (int t = 0; t < ms; ++t) {
        for (int k = 0; k < SCARA_STEP_HZ / SCARA_CONTROL_HZ; ++k) {
            uint8_t directions;
            uint8_t steps = sc_step_tick(&core, &directions);
            for (int j = 0; j < SCARA_JOINTS; ++j)
                if (steps & (1u << j))
                    truth[j] += (directions & (1u << j)) ? 1 : -1;
        }
        now_us += 1000;
        if (keep_alive && now_us % 100000 == 0) {
            uint8_t counter[4] = {1, 0, 0, 0};
            send(SP_HEARTBEAT, counter, 4);
        }
        sc_control(&core, now_us, inputs_now());
    }
}

static void sync_truth(void)
{
    for (int j = 0; j < SCARA_JOINTS; ++j)
        truth[j] = core.joint[j].position;
}

static float position(int j)
{
    float positions[SCARA_JOINTS], velocities[SCARA_JOINTS];
    sc_snapshot(&core, positions, velocities);
    return positions[j];
}

static float velocity(int j)
{
    float positions[SCARA_JOINTS], velocities[SCARA_JOINTS];
    sc_snapshot(&core, positions, velocities);
    return velocities[j];
}

static const float PARK[SCARA_JOINTS] = SCARA_PARK_POSITION;

static void test_crc_and_framing(void)
{
    CHECK(sp_crc16((const uint8_t *)"123456789", 9, 0xFFFF) == 0x29B1);
    uint8_t payload[3] = {1, 2, 3}, frame[SP_MAX_FRAME];
    uint16_t size = sp_encode(SP_GRIPPER, 513, payload, 3, frame);
    CHECK(size == 13 && frame[0] == 0xA5 && frame[1] == 0x5A && frame[4] == 1 && frame[5] == 2);
    CHECK(sp_encode(SP_GRIPPER, 0, payload, SP_MAX_PAYLOAD + 1, frame) == 0);

    sp_parser parser;
    sp_frame out;
    sp_parser_init(&parser);
    const uint8_t noise[] = {0x00, 0xA5, 0x13, 0xA5, 0xA5};
    int got = 0;
    for (unsigned i = 0; i < sizeof noise; ++i)
        got += sp_parser_feed(&parser, noise[i], &out);
    for (uint16_t i = 0; i < size; ++i)
        got += sp_parser_feed(&parser, frame[i], &out);
    CHECK(got == 1 && out.type == SP_GRIPPER && out.sequence == 513 && out.length == 3 && out.payload[2] == 3);

    uint8_t corrupt[SP_MAX_FRAME];
    memcpy(corrupt, frame, size);
    corrupt[9] ^= 0x10;
    got = 0;
    for (uint16_t i = 0; i < size; ++i)
        got += sp_parser_feed(&parser, corrupt[i], &out);
    CHECK(got == 0 && parser.crc_errors == 1);
    for (uint16_t i = 0; i < size; ++i)
        got += sp_parser_feed(&parser, frame[i], &out);
    CHECK(got == 1 && parser.frames == 2);

    uint8_t bad_version[SP_MAX_FRAME];
    memcpy(bad_version, frame, size);
    bad_version[2] = 9;
    got = 0;
    for (uint16_t i = 0; i < size; ++i)
        got += sp_parser_feed(&parser, bad_version[i], &out);
    CHECK(got == 0 && parser.bad_headers >= 1);

    /* A frame that follows a truncated one (its sync inside the bytes the parser is waiting on) is found. */
    got = 0;
    for (uint16_t i = 0; i < 6; ++i)
        got += sp_parser_feed(&parser, frame[i], &out);
    for (int repeat = 0; repeat < 2; ++repeat)
        for (uint16_t i = 0; i < size; ++i)
            got += sp_parser_feed(&parser, frame[i], &out);
    CHECK(got >= 1);
}

static void test_handshake_and_errors(void)
{
    start(PARK);
    uint8_t hello[2] = {SP_VERSION, SCARA_JOINTS};
    send(SP_HELLO, hello, 2);
    CHECK(host.count[SP_HELLO_ACK] == 1);
    CHECK(host.last_payload[SP_HELLO_ACK][0] == SP_VERSION && host.last_payload[SP_HELLO_ACK][1] == SCARA_JOINTS);
    CHECK(sp_get_u16(host.last_payload[SP_HELLO_ACK] + 2) == SCARA_FIRMWARE_VERSION);
    CHECK(strncmp((const char *)host.last_payload[SP_HELLO_ACK] + 4, SCARA_MODEL_NAME, 16) == 0);
    uint8_t wrong[2] = {2, SCARA_JOINTS};
    send(SP_HELLO, wrong, 2);
    CHECK(host.count[SP_ERROR] == 1 && sp_get_u16(host.last_payload[SP_ERROR]) == 1);
    uint8_t short_payload[3] = {0, 0, 0};
    send(SP_JOINT_VELOCITY, short_payload, 3);
    CHECK(host.count[SP_ERROR] == 2 && sp_get_u16(host.last_payload[SP_ERROR]) == 2);
    CHECK(velocity(0) == 0.0f);
}

static void test_periodic_frames(void)
{
    start(PARK);
    run(1000, 1);
    CHECK(host.count[SP_JOINT_STATE] >= 99 && host.count[SP_JOINT_STATE] <= 101);
    CHECK(host.count[SP_HEARTBEAT] >= 9 && host.count[SP_HEARTBEAT] <= 11);
    CHECK(host.last_length[SP_JOINT_STATE] == 37);
    float elbow = sp_get_f32(host.last_payload[SP_JOINT_STATE] + 8);
    CHECK(fabsf(elbow - PARK[1]) < 1e-3f);
}

static void test_velocity_ramp_and_clamp(void)
{
    start(PARK);
    sync_truth();
    send_velocity(1.0f, 0.0f, 0.0f, 0.0f);
    run(10, 1);
    /* 10 control ticks at 6 rad/s^2: 0.06 rad/s (one tick of rounding) */
    CHECK(fabsf(velocity(0) - 0.06f) < 0.006f);
    send_velocity(1.0f, 0.0f, 0.0f, 0.0f);
    run(400, 1);
    send_velocity(1.0f, 0.0f, 0.0f, 0.0f);
    CHECK(fabsf(velocity(0) - 1.0f) < 1e-3f);
    float before = position(0);
    run(100, 1);
    send_velocity(1.0f, 0.0f, 0.0f, 0.0f);
    CHECK(fabsf(position(0) - before - 0.1f) < 0.003f);
    CHECK(core.joint[0].position == truth[0]);
    send_velocity(50.0f, -50.0f, 0.0f, 0.0f);
    run(300, 1);
    CHECK(fabsf(velocity(0) - 1.5f) < 1e-3f && fabsf(velocity(1) + 2.0f) < 1e-3f);
}

static void test_host_silence_stops_until_a_new_command(void)
{
    start(PARK);
    sync_truth();
    send_velocity(0.0f, 0.5f, 0.0f, 0.0f);
    run(240, 0);
    CHECK(!(sc_flags(&core) & SP_FLAG_HEARTBEAT_LOST) && velocity(1) > 0.49f);
    run(20, 0);
    CHECK(sc_flags(&core) & SP_FLAG_HEARTBEAT_LOST);
    run(100, 0);
    CHECK(velocity(1) == 0.0f);
    uint8_t counter[4] = {2, 0, 0, 0};
    send(SP_HEARTBEAT, counter, 4);
    run(100, 1);
    CHECK(velocity(1) == 0.0f && (sc_flags(&core) & SP_FLAG_HEARTBEAT_LOST));
    send_velocity(0.0f, 0.5f, 0.0f, 0.0f);
    run(200, 1);
    CHECK(!(sc_flags(&core) & SP_FLAG_HEARTBEAT_LOST) && velocity(1) > 0.49f);
}

static void test_estop_latches_zero(void)
{
    start(PARK);
    sync_truth();
    send_velocity(0.0f, 0.0f, 0.0f, 1.0f);
    run(300, 1);
    uint8_t on = 1, off = 0;
    send(SP_ESTOP, &on, 1);
    run(1, 1);
    CHECK(velocity(3) == 0.0f && (sc_flags(&core) & SP_FLAG_ESTOP));
    send_velocity(0.0f, 0.0f, 0.0f, 1.0f);
    run(200, 1);
    CHECK(velocity(3) == 0.0f);
    send(SP_ESTOP, &off, 1);
    run(50, 1);
    CHECK(velocity(3) == 0.0f && !(sc_flags(&core) & SP_FLAG_ESTOP));
    send_velocity(0.0f, 0.0f, 0.0f, 1.0f);
    run(50, 1);
    CHECK(velocity(3) > 0.2f);
}

static void test_position_limits_hold(void)
{
    float near_top[SCARA_JOINTS] = {0.0f, 0.0f, 0.14f, 0.0f};
    start(near_top);
    sync_truth();
    for (int t = 0; t < 20; ++t) {
        send_velocity(0.0f, 0.0f, 0.25f, 0.0f);
        run(50, 0);
    }
    CHECK(position(2) <= UPPER[2] + 1e-4f && position(2) > UPPER[2] - 0.01f);
    CHECK(velocity(2) == 0.0f && (sc_flags(&core) & SP_FLAG_AT_LIMIT));
    send_velocity(0.0f, 0.0f, -0.1f, 0.0f);
    run(200, 1);
    CHECK(velocity(2) < -0.09f && !(sc_flags(&core) & SP_FLAG_AT_LIMIT));
}

static void test_homing_finds_the_switch_and_backs_off(void)
{
    start(PARK);
    sync_truth();
    /* The true joint is 0.05 rad above where the core believes it is: homing must correct that. */
    truth[0] = core.joint[0].position + (int32_t)lroundf(0.05f * SPU[0]);
    float distance = PARK[0] + 0.05f - SWITCH[0];
    uint8_t mask = 1u;
    send(SP_HOME, &mask, 1);
    run(5, 1);
    CHECK(sc_flags(&core) & SP_FLAG_HOMING);
    send_velocity(1.0f, 0.0f, 0.0f, 0.0f); /* ignored while homing */
    run((int)(1000.0f * distance / 0.5f) + 2000, 1);
    CHECK(!(sc_flags(&core) & SP_FLAG_HOMING) && core.joint[0].homed);
    int32_t switch_steps = (int32_t)lroundf(SWITCH[0] * SPU[0]);
    CHECK(truth[0] > switch_steps && truth[0] <= switch_steps + 3);
    CHECK(core.joint[0].position == truth[0]);
    CHECK(!(sc_flags(&core) & SP_FLAG_HOMED)); /* the other joints are not homed */
}

static void test_gripper_and_vacuum(void)
{
    start(PARK);
    uint8_t on = 1;
    send(SP_GRIPPER, &on, 1);
    sc_control(&core, now_us += 1000, (sc_inputs){0, 1});
    CHECK((sc_flags(&core) & SP_FLAG_SUCTION) && (sc_flags(&core) & SP_FLAG_PART_HELD));
    sc_control(&core, now_us += 1000, (sc_inputs){0, 0});
    CHECK((sc_flags(&core) & SP_FLAG_SUCTION) && !(sc_flags(&core) & SP_FLAG_PART_HELD));
}

static void test_nan_velocity_is_zero(void)
{
    start(PARK);
    send_velocity(NAN, 0.0f, 0.0f, 0.0f);
    run(100, 1);
    CHECK(velocity(0) == 0.0f);
}

int main(void)
{
    test_crc_and_framing();
    test_handshake_and_errors();
    test_periodic_frames();
    test_velocity_ramp_and_clamp();
    test_host_silence_stops_until_a_new_command();
    test_estop_latches_zero();
    test_position_limits_hold();
    test_homing_finds_the_switch_and_backs_off();
    test_gripper_and_vacuum();
    test_nan_velocity_is_zero();
    printf("%d passed, %d failed\n", passed, failed);
    return failed != 0;
}
