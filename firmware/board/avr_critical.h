/* The core's critical sections on the AVR: interrupts off, restored after (the step tick shares joint state). */
#ifndef AVR_CRITICAL_H
#define AVR_CRITICAL_H
#include <util/atomic.h>
#define SC_CRITICAL_BEGIN ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
#define SC_CRITICAL_END }
#endif
