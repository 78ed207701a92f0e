/*
 * Board layer of the SCARA controller: ATmega2560 on an Arduino Mega 2560 with a RAMPS 1.4 shield (pin map
 * in include/scara_config.h). UART0 at 115200 baud with interrupt-driven ring buffers, Timer1 at
 * SCARA_STEP_HZ for the step pulses (and the microsecond clock), GPIO for step/dir/enable, the limit
 * switches, the suction valve and the vacuum sensor. Everything else is the portable core.
 */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "avr_critical.h"
#include "scara_core.h"

#define RX_SIZE 128u
#define TX_SIZE 256u

static sc_core core;
static volatile uint8_t rx_buffer[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t tx_buffer[TX_SIZE];
static volatile uint8_t tx_head, tx_tail;
static volatile uint32_t ticks;

static void uart_write(void *context, const uint8_t *bytes, uint16_t length)
{
    (void)context;
    for (uint16_t i = 0; i < length; ++i) {
        uint8_t next = (uint8_t)(tx_head + 1);
        while (next == tx_tail) {
        } /* the link is saturated: wait for the transmitter (it drains at 11.5 kB/s) */
        tx_buffer[tx_head] = bytes[i];
        tx_head = next;
        UCSR0B |= _BV(UDRIE0);
    }
}

ISR(USART0_RX_vect)
{
    uint8_t byte = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1) % RX_SIZE);
    if (next != rx_tail) {
        rx_buffer[rx_head] = byte;
        rx_head = next;
    }
}

ISR(USART0_UDRE_vect)
{
    if (tx_head == tx_tail) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        return;
    }
    UDR0 = tx_buffer[tx_tail];
    tx_tail = (uint8_t)(tx_tail + 1);
}

/* STEP and DIR pins of each joint, in joint order (see the pin map). */
static void set_pins(uint8_t steps, uint8_t directions)
{
    if (directions & 1u) PORTF |= _BV(PF1); else PORTF &= (uint8_t)~_BV(PF1);
    if (directions & 2u) PORTF |= _BV(PF7); else PORTF &= (uint8_t)~_BV(PF7);
    if (directions & 4u) PORTL |= _BV(PL1); else PORTL &= (uint8_t)~_BV(PL1);
    if (directions & 8u) PORTA |= _BV(PA6); else PORTA &= (uint8_t)~_BV(PA6);
    if (steps & 1u) PORTF |= _BV(PF0);
    if (steps & 2u) PORTF |= _BV(PF6);
    if (steps & 4u) PORTL |= _BV(PL3);
    if (steps & 8u) PORTA |= _BV(PA4);
}

ISR(TIMER1_COMPA_vect)
{
    uint8_t directions;
    uint8_t steps = sc_step_tick(&core, &directions);
    set_pins(steps, directions);
    ticks++;
    /* The drivers latch on the rising edge; the pulse is the time to here (> 1 us at 16 MHz). */
    PORTF &= (uint8_t)~(_BV(PF0) | _BV(PF6));
    PORTL &= (uint8_t)~_BV(PL3);
    PORTA &= (uint8_t)~_BV(PA4);
}

static uint32_t micros(void)
{
    uint32_t count;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { count = ticks; }
    return count * (1000000UL / SCARA_STEP_HZ);
}

static sc_inputs read_inputs(void)
{
    sc_inputs inputs = {0, 0};
    if (!(PINE & _BV(PE5))) inputs.switches |= 1u;
    if (!(PINJ & _BV(PJ1))) inputs.switches |= 2u;
    if (!(PIND & _BV(PD3))) inputs.switches |= 4u;
    if (!(PINE & _BV(PE4))) inputs.switches |= 8u;
    inputs.vacuum = !(PINJ & _BV(PJ0));
    return inputs;
}

static void setup_pins(void)
{
    DDRF |= _BV(PF0) | _BV(PF1) | _BV(PF6) | _BV(PF7) | _BV(PF2);
    DDRL |= _BV(PL3) | _BV(PL1);
    DDRA |= _BV(PA4) | _BV(PA6) | _BV(PA2);
    DDRD |= _BV(PD7);
    DDRK |= _BV(PK0);
    DDRB |= _BV(PB4);
    /* drivers enabled (active low) */
    PORTD &= (uint8_t)~_BV(PD7);
    PORTF &= (uint8_t)~_BV(PF2);
    PORTK &= (uint8_t)~_BV(PK0);
    PORTA &= (uint8_t)~_BV(PA2);
    /* switches and the vacuum sensor: inputs with pull-ups */
    PORTE |= _BV(PE5) | _BV(PE4);
    PORTJ |= _BV(PJ1) | _BV(PJ0);
    PORTD |= _BV(PD3);
}

static void setup_uart(void)
{
    UCSR0A = _BV(U2X0);
    UBRR0 = (uint16_t)(F_CPU / 8UL / 115200UL - 1UL); /* 16: 117647 baud, 2.1 % */
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
}

static void setup_timer(void)
{
    TCCR1A = 0;
    TCCR1B = _BV(WGM12) | _BV(CS11); /* CTC, clk/8 */
    OCR1A = (uint16_t)(F_CPU / 8UL / SCARA_STEP_HZ - 1UL);
    TIMSK1 = _BV(OCIE1A);
}

static void start_position(int32_t steps[SCARA_JOINTS])
{
    static const float PARK[SCARA_JOINTS] = SCARA_PARK_POSITION;
    static const float STEPS_PER_UNIT[SCARA_JOINTS] = SCARA_STEPS_PER_UNIT;
    if (eeprom_read_dword((const uint32_t *)0) == SCARA_EEPROM_MAGIC) {
        for (uint8_t j = 0; j < SCARA_JOINTS; ++j)
            steps[j] = (int32_t)eeprom_read_dword((const uint32_t *)(uintptr_t)(4u + 4u * j));
        return;
    }
    for (uint8_t j = 0; j < SCARA_JOINTS; ++j)
        steps[j] = (int32_t)(PARK[j] * STEPS_PER_UNIT[j]);
}

int main(void)
{
    int32_t start[SCARA_JOINTS];
    start_position(start);
    sc_init(&core, start, uart_write, 0);
    setup_pins();
    setup_uart();
    setup_timer();
    sei();
    uint32_t next_control = 0;
    for (;;) {
        while (rx_tail != rx_head) {
            uint8_t byte = rx_buffer[rx_tail];
            rx_tail = (uint8_t)((rx_tail + 1) % RX_SIZE);
            sc_receive(&core, byte, micros());
        }
        uint32_t now = micros();
        if ((int32_t)(now - next_control) >= 0) {
            sc_control(&core, now, read_inputs());
            next_control += 1000000UL / SCARA_CONTROL_HZ;
            if (core.suction) PORTB |= _BV(PB4); else PORTB &= (uint8_t)~_BV(PB4);
        }
    }
}
