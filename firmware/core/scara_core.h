/*
 * The SCARA controller's portable core: the protocol's firmware side, motion and safety. No AVR header: the
 * board layer (board/avr_main.c) feeds it bytes, ticks and switch states and drives the pins it returns; the
 * host build runs the same code in test/test_core.c and the simavr harness runs the AVR build.
 *
 * Timing contract: sc_step_tick() at SCARA_STEP_HZ (from a timer interrupt), sc_control() at
 * SCARA_CONTROL_HZ and sc_receive() for every received byte (both from the main loop). The fields the
 * step tick touches (position, accumulator) and reads (rate, direction) are shared with the main loop: the
 * board wraps sc_control() and sc_snapshot() in a critical section (SC_CRITICAL_BEGIN/END).
 *
 * Behaviour (docs/serial_protocol.md): HELLO -> HELLO_ACK; JOINT_STATE at 100 Hz and HEARTBEAT at 10 Hz;
 * no valid host frame for 250 ms -> every joint ramps to zero (HEARTBEAT_LOST) until a new JOINT_VELOCITY;
 * ESTOP(1) latches zero velocity (immediate stop) until ESTOP(0); JOINT_VELOCITY set-points are clamped to
 * the velocity limit and reached with the acceleration limit, and each joint brakes so that it stops at its
 * position limits; HOME(mask) seeks each joint's limit switch, sets the position there and backs off until
 * the switch releases; GRIPPER switches the suction output.
 */
#ifndef SCARA_CORE_H
#define SCARA_CORE_H

#include <stdint.h>

#include "scara_config.h"
#include "scara_protocol.h"

#ifndef SC_CRITICAL_BEGIN
#define SC_CRITICAL_BEGIN
#define SC_CRITICAL_END
#endif

typedef void (*sc_write_fn)(void *context, const uint8_t *bytes, uint16_t length);

enum sc_homing { SC_HOMING_IDLE = 0, SC_HOMING_SEEK, SC_HOMING_BACKOFF };

typedef struct {
    volatile int32_t position;    /* steps, counted by the step tick */
    volatile int32_t rate;        /* steps/s now (signed), written by sc_control */
    uint32_t accumulator;         /* step phase, in steps x SCARA_STEP_HZ */
    int32_t target;               /* steps/s commanded */
    int32_t max_rate;             /* steps/s */
    int32_t accel_per_tick;       /* steps/s gained per control tick */
    int32_t accel;                /* steps/s^2 */
    int32_t lower, upper, switch_position; /* steps */
    int32_t homing_rate, backoff_rate;     /* steps/s */
    float steps_per_unit;
    uint8_t homing;               /* enum sc_homing */
    uint8_t homed;
    uint8_t at_limit;
} sc_joint;

typedef struct {
    sc_joint joint[SCARA_JOINTS];
    sp_parser parser;
    sc_write_fn write;
    void *write_context;
    uint32_t now_us;
    uint32_t last_host_us;
    uint32_t next_state_us, next_heartbeat_us;
    uint32_t heartbeat;
    uint16_t sequence;
    uint8_t estop, heartbeat_lost, suction, part_held;
    uint32_t malformed;
} sc_core;

/* Inputs the board reads each control tick: bit j = limit switch of joint j pressed; vacuum = part held. */
typedef struct {
    uint8_t switches;
    uint8_t vacuum;
} sc_inputs;

void sc_init(sc_core *core, const int32_t start_steps[SCARA_JOINTS], sc_write_fn write, void *context);
/* One received byte at time now_us; a completed frame is acted on at once. */
void sc_receive(sc_core *core, uint8_t byte, uint32_t now_us);
/* The control tick: watchdog, homing, ramps, limits, and the periodic frames to the host. */
void sc_control(sc_core *core, uint32_t now_us, sc_inputs inputs);
/* The step tick: bit j of the result = a step pulse on joint j now; *directions bit j = joint j moves up. */
uint8_t sc_step_tick(sc_core *core, uint8_t *directions);
/* Position (unit) and velocity (unit/s) of every joint. */
void sc_snapshot(const sc_core *core, float positions[SCARA_JOINTS], float velocities[SCARA_JOINTS]);
uint8_t sc_flags(const sc_core *core);

#endif
