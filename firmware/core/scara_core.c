/* The SCARA controller's portable core (see scara_core.h). */
#include "scara_core.h"

#include <string.h>

static const float STEPS_PER_UNIT[SCARA_JOINTS] = SCARA_STEPS_PER_UNIT;
static const float VELOCITY_LIMIT[SCARA_JOINTS] = SCARA_VELOCITY_LIMIT;
static const float ACCELERATION_LIMIT[SCARA_JOINTS] = SCARA_ACCELERATION_LIMIT;
static const float LOWER_LIMIT[SCARA_JOINTS] = SCARA_LOWER_LIMIT;
static const float UPPER_LIMIT[SCARA_JOINTS] = SCARA_UPPER_LIMIT;
static const float SWITCH_POSITION[SCARA_JOINTS] = SCARA_SWITCH_POSITION;
static const float HOMING_SPEED[SCARA_JOINTS] = SCARA_HOMING_SPEED;
static const float BACKOFF_SPEED[SCARA_JOINTS] = SCARA_BACKOFF_SPEED;

static int32_t to_steps(float value, float steps_per_unit)
{
    float steps = value * steps_per_unit;
    return (int32_t)(steps >= 0.0f ? steps + 0.5f : steps - 0.5f);
}

static int32_t clamp(int32_t value, int32_t low, int32_t high)
{
    return value < low ? low : value > high ? high : value;
}

static void send(sc_core *core, uint8_t type, const uint8_t *payload, uint16_t length)
{
    uint8_t frame[SP_MAX_FRAME];
    uint16_t size = sp_encode(type, core->sequence++, payload, length, frame);
    if (size && core->write)
        core->write(core->write_context, frame, size);
}

static void send_error(sc_core *core, uint16_t code, const char *text)
{
    uint8_t payload[SP_MAX_PAYLOAD];
    uint8_t length = (uint8_t)strlen(text);
    if (length > SP_MAX_PAYLOAD - 3)
        length = SP_MAX_PAYLOAD - 3;
    sp_put_u16(payload, code);
    payload[2] = length;
    memcpy(payload + 3, text, length);
    send(core, SP_ERROR, payload, (uint16_t)(3 + length));
}

void sc_init(sc_core *core, const int32_t start_steps[SCARA_JOINTS], sc_write_fn write, void *context)
{
    memset(core, 0, sizeof *core);
    sp_parser_init(&core->parser);
    core->write = write;
    core->write_context = context;
    for (uint8_t j = 0; j < SCARA_JOINTS; ++j) {
        sc_joint *joint = &core->joint[j];
        float spu = STEPS_PER_UNIT[j];
        joint->steps_per_unit = spu;
        joint->position = start_steps[j];
        joint->max_rate = to_steps(VELOCITY_LIMIT[j], spu);
        joint->accel = to_steps(ACCELERATION_LIMIT[j], spu);
        joint->accel_per_tick = joint->accel / SCARA_CONTROL_HZ > 0 ? joint->accel / SCARA_CONTROL_HZ : 1;
        joint->lower = to_steps(LOWER_LIMIT[j], spu);
        joint->upper = to_steps(UPPER_LIMIT[j], spu);
        joint->switch_position = to_steps(SWITCH_POSITION[j], spu);
        joint->homing_rate = to_steps(HOMING_SPEED[j], spu);
        joint->backoff_rate = to_steps(BACKOFF_SPEED[j], spu);
    }
}

static void stop_all(sc_core *core)
{
    for (uint8_t j = 0; j < SCARA_JOINTS; ++j)
        core->joint[j].target = 0;
}

static void handle(sc_core *core, const sp_frame *frame)
{
    static const uint8_t SIZES[] = {[SP_HELLO] = 2, [SP_HEARTBEAT] = 4, [SP_JOINT_VELOCITY] = 16,
                                    [SP_ESTOP] = 1, [SP_GRIPPER] = 1, [SP_HOME] = 1};
    if (frame->type >= sizeof SIZES || SIZES[frame->type] == 0) {
        core->malformed++;
        return;
    }
    if (frame->length != SIZES[frame->type]) {
        core->malformed++;
        send_error(core, 2, "malformed payload");
        return;
    }
    const uint8_t *payload = frame->payload;
    switch (frame->type) {
    case SP_HELLO: {
        if (payload[0] != SP_VERSION || payload[1] != SCARA_JOINTS) {
            send_error(core, 1, "unsupported protocol version or joint count");
            return;
        }
        uint8_t ack[20] = {SP_VERSION, SCARA_JOINTS};
        sp_put_u16(ack + 2, SCARA_FIRMWARE_VERSION);
        strncpy((char *)ack + 4, SCARA_MODEL_NAME, 16);
        send(core, SP_HELLO_ACK, ack, sizeof ack);
        break;
    }
    case SP_JOINT_VELOCITY:
        core->heartbeat_lost = 0;
        for (uint8_t j = 0; j < SCARA_JOINTS; ++j) {
            sc_joint *joint = &core->joint[j];
            float value = sp_get_f32(payload + 4 * j);
            int32_t target = value != value ? 0 : to_steps(value, joint->steps_per_unit); /* NaN -> 0 */
            if (joint->homing == SC_HOMING_IDLE)
                joint->target = core->estop ? 0 : clamp(target, -joint->max_rate, joint->max_rate);
        }
        break;
    case SP_ESTOP:
        core->estop = payload[0] != 0;
        if (core->estop) {
            for (uint8_t j = 0; j < SCARA_JOINTS; ++j) {
                core->joint[j].target = 0;
                core->joint[j].homing = SC_HOMING_IDLE;
                SC_CRITICAL_BEGIN
                core->joint[j].rate = 0;
                SC_CRITICAL_END
            }
        }
        break;
    case SP_GRIPPER:
        core->suction = payload[0] != 0;
        break;
    case SP_HOME:
        for (uint8_t j = 0; j < SCARA_JOINTS; ++j)
            if ((payload[0] >> j) & 1u && !core->estop) {
                core->joint[j].homing = SC_HOMING_SEEK;
                core->joint[j].homed = 0;
            }
        break;
    default: /* HEARTBEAT: being valid is all it has to be */
        break;
    }
}

void sc_receive(sc_core *core, uint8_t byte, uint32_t now_us)
{
    sp_frame frame;
    if (sp_parser_feed(&core->parser, byte, &frame)) {
        core->last_host_us = now_us;
        handle(core, &frame);
    }
}

/* Rate toward target within the acceleration limit, braking to stop at the position limits. */
static void ramp(sc_joint *joint, int32_t target, int enforce_limits)
{
    int32_t rate = joint->rate;
    int32_t position = joint->position;
    joint->at_limit = 0;
    if (enforce_limits) {
        int32_t braking = (rate * rate) / (2 * joint->accel) + 1; /* |rate| <= SCARA_STEP_HZ: no overflow */
        if (target > 0 && position + braking >= joint->upper) {
            target = 0;
            joint->at_limit = 1;
        }
        if (target < 0 && position - braking <= joint->lower) {
            target = 0;
            joint->at_limit = 1;
        }
    }
    if (rate < target)
        rate = rate + joint->accel_per_tick > target ? target : rate + joint->accel_per_tick;
    else if (rate > target)
        rate = rate - joint->accel_per_tick < target ? target : rate - joint->accel_per_tick;
    if (enforce_limits && ((rate > 0 && position >= joint->upper) || (rate < 0 && position <= joint->lower))) {
        rate = 0;
        joint->at_limit = 1;
    }
    joint->rate = rate;
}

static void home(sc_joint *joint, int pressed)
{
    if (joint->homing == SC_HOMING_SEEK) {
        if (pressed) {
            joint->rate = 0;
            joint->position = joint->switch_position;
            joint->accumulator = 0;
            joint->homing = SC_HOMING_BACKOFF;
        } else {
            ramp(joint, -joint->homing_rate, 0);
        }
    } else if (joint->homing == SC_HOMING_BACKOFF) {
        if (!pressed) {
            joint->rate = 0;
            joint->target = 0;
            joint->homing = SC_HOMING_IDLE;
            joint->homed = 1;
        } else {
            joint->rate = joint->backoff_rate;
        }
    }
}

void sc_control(sc_core *core, uint32_t now_us, sc_inputs inputs)
{
    core->now_us = now_us;
    core->part_held = core->suction && inputs.vacuum;
    if ((uint32_t)(now_us - core->last_host_us) > SCARA_HOST_TIMEOUT_US && !core->heartbeat_lost) {
        core->heartbeat_lost = 1;
        stop_all(core);
    }
    for (uint8_t j = 0; j < SCARA_JOINTS; ++j) {
        sc_joint *joint = &core->joint[j];
        SC_CRITICAL_BEGIN
        if (core->estop)
            joint->rate = 0;
        else if (joint->homing != SC_HOMING_IDLE)
            home(joint, (inputs.switches >> j) & 1u);
        else
            ramp(joint, joint->target, 1);
        SC_CRITICAL_END
    }
    if ((int32_t)(now_us - core->next_state_us) >= 0) {
        uint8_t payload[37];
        float positions[SCARA_JOINTS], velocities[SCARA_JOINTS];
        sc_snapshot(core, positions, velocities);
        sp_put_u32(payload, now_us);
        for (uint8_t j = 0; j < SCARA_JOINTS; ++j) {
            sp_put_f32(payload + 4 + 4 * j, positions[j]);
            sp_put_f32(payload + 20 + 4 * j, velocities[j]);
        }
        payload[36] = sc_flags(core);
        send(core, SP_JOINT_STATE, payload, sizeof payload);
        core->next_state_us = now_us + SCARA_STATE_PERIOD_US;
    }
    if ((int32_t)(now_us - core->next_heartbeat_us) >= 0) {
        uint8_t payload[4];
        sp_put_u32(payload, ++core->heartbeat);
        send(core, SP_HEARTBEAT, payload, sizeof payload);
        core->next_heartbeat_us = now_us + SCARA_HEARTBEAT_PERIOD_US;
    }
}

uint8_t sc_step_tick(sc_core *core, uint8_t *directions)
{
    uint8_t steps = 0;
    *directions = 0;
    for (uint8_t j = 0; j < SCARA_JOINTS; ++j) {
        sc_joint *joint = &core->joint[j];
        int32_t rate = joint->rate;
        uint32_t speed = (uint32_t)(rate < 0 ? -rate : rate);
        if (rate > 0)
            *directions |= (uint8_t)(1u << j);
        joint->accumulator += speed;
        if (joint->accumulator >= (uint32_t)SCARA_STEP_HZ) {
            joint->accumulator -= (uint32_t)SCARA_STEP_HZ;
            joint->position += rate > 0 ? 1 : -1;
            steps |= (uint8_t)(1u << j);
        }
    }
    return steps;
}

void sc_snapshot(const sc_core *core, float positions[SCARA_JOINTS], float velocities[SCARA_JOINTS])
{
    for (uint8_t j = 0; j < SCARA_JOINTS; ++j) {
        const sc_joint *joint = &core->joint[j];
        int32_t position, rate;
        SC_CRITICAL_BEGIN
        position = joint->position;
        rate = joint->rate;
        SC_CRITICAL_END
        positions[j] = (float)position / joint->steps_per_unit;
        velocities[j] = (float)rate / joint->steps_per_unit;
    }
}

uint8_t sc_flags(const sc_core *core)
{
    uint8_t flags = 0, homing = 0, homed = 1, at_limit = 0;
    for (uint8_t j = 0; j < SCARA_JOINTS; ++j) {
        homing |= core->joint[j].homing != SC_HOMING_IDLE;
        homed &= core->joint[j].homed;
        at_limit |= core->joint[j].at_limit;
    }
    if (core->estop)
        flags |= SP_FLAG_ESTOP;
    if (core->heartbeat_lost)
        flags |= SP_FLAG_HEARTBEAT_LOST;
    if (core->suction)
        flags |= SP_FLAG_SUCTION;
    if (core->part_held)
        flags |= SP_FLAG_PART_HELD;
    if (at_limit)
        flags |= SP_FLAG_AT_LIMIT;
    if (homing)
        flags |= SP_FLAG_HOMING;
    if (homed)
        flags |= SP_FLAG_HOMED;
    return flags;
}
