/*
 * SCARA controller configuration: pin map, steps per unit, limits. The one place a lab edits for its robot.
 *
 * Board: Arduino Mega 2560 (ATmega2560, 16 MHz) with a RAMPS 1.4 shield, four step/dir drivers
 * (A4988 / DRV8825 class, 1/8 microstepping) and one limit switch per joint (normally open, to ground,
 * internal pull-up: a pressed switch reads 0). Joint order, units and signs are those of the ROS driver
 * (docs/serial_protocol.md): shoulder rad, elbow rad, quill m (positive down), wrist rad.
 *
 * | joint    | RAMPS axis | STEP  | DIR   | ENABLE | limit switch         |
 * |----------|------------|-------|-------|--------|----------------------|
 * | shoulder | X          | PF0 (A0)  | PF1 (A1)  | PD7 (D38) | X_MIN  PE5 (D3)  |
 * | elbow    | Y          | PF6 (A6)  | PF7 (A7)  | PF2 (A2)  | Y_MIN  PJ1 (D14) |
 * | quill    | Z          | PL3 (D46) | PL1 (D48) | PK0 (A8)  | Z_MIN  PD3 (D18) |
 * | wrist    | E0         | PA4 (D26) | PA6 (D28) | PA2 (D24) | X_MAX  PE4 (D2)  |
 *
 * Suction valve: the D10 MOSFET output (PB4). Vacuum sensor (part held): Y_MAX PJ0 (D15), reads 0 when held.
 * Serial: UART0 (the USB port of the Mega), 115200 baud 8N1.
 */
#ifndef SCARA_CONFIG_H
#define SCARA_CONFIG_H

#define SCARA_JOINTS 4
#define SCARA_FIRMWARE_VERSION 0x0200u
#define SCARA_MODEL_NAME "scara-avr-ramps"

/* Step generation: one timer interrupt per tick, at most one step per joint per tick. */
#define SCARA_STEP_HZ 10000L
/* Motion control (ramps, limits, homing, watchdog) runs at this rate. */
#define SCARA_CONTROL_HZ 1000L
/* Frames sent to the host. */
#define SCARA_STATE_PERIOD_US 10000UL     /* JOINT_STATE at 100 Hz */
#define SCARA_HEARTBEAT_PERIOD_US 100000UL /* HEARTBEAT at 10 Hz */
/* No valid frame from the host for this long: every joint ramps to zero (flag HEARTBEAT_LOST). */
#define SCARA_HOST_TIMEOUT_US 250000UL

/*
 * Per joint: steps per unit (microsteps per rad or per m, through the gearing), velocity limit (unit/s),
 * acceleration limit (unit/s^2), position limits (unit) and the position of the limit switch, which sits at
 * the lower end of each joint's travel (homing drives toward it, then backs off until it releases).
 *
 * shoulder, elbow: 200 steps x 8 microsteps x 5:1 belt = 8000 steps/rev = 1273.24 steps/rad.
 * quill: 200 x 2 (half step) on a 20 mm lead screw = 20000 steps/m.
 * wrist: 200 x 8 x 2:1 = 3200 steps/rev = 509.30 steps/rad.
 * Limits as in scara_description.kinematics.ScaraKinematics (J1 +-132 deg, J2 +-145 deg, quill 0..0.15 m,
 * J4 +-360 deg; 1.5, 2.0 rad/s, 0.25 m/s, 3.0 rad/s). Every velocity limit stays below SCARA_STEP_HZ steps/s.
 */
#define SCARA_STEPS_PER_UNIT {1273.2395f, 1273.2395f, 20000.0f, 509.29582f}
#define SCARA_VELOCITY_LIMIT {1.5f, 2.0f, 0.25f, 3.0f}
#define SCARA_ACCELERATION_LIMIT {6.0f, 8.0f, 2.0f, 12.0f}
#define SCARA_LOWER_LIMIT {-2.3038346f, -2.5307274f, 0.0f, -6.2831853f}
#define SCARA_UPPER_LIMIT {2.3038346f, 2.5307274f, 0.15f, 6.2831853f}
#define SCARA_SWITCH_POSITION {-2.3038346f, -2.5307274f, 0.0f, -6.2831853f}
/* Homing: seek the switch at this speed (unit/s), back off slower until it releases. */
#define SCARA_HOMING_SPEED {0.5f, 0.5f, 0.05f, 1.0f}
#define SCARA_BACKOFF_SPEED {0.05f, 0.05f, 0.005f, 0.1f}

/* Power-on position when the EEPROM holds none (the robot parked there), in units. */
#define SCARA_PARK_POSITION {0.2f, 1.5f, 0.05f, 0.3f}
/* EEPROM: magic u32, then four i32 step counts (the position the robot was parked at). */
#define SCARA_EEPROM_MAGIC 0x53434152UL

#endif
