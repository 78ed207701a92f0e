/*
 * scara_firmware_sim: the AVR build of the firmware (build/scara_firmware.elf) run in simavr, its UART0 on a
 * pseudo-terminal linked at --link, the steppers modelled from the STEP/DIR pins and the limit switches and
 * the vacuum sensor driven from that model.
 *
 * The simulated ATmega2560 is paced to the wall clock (16 MHz), so the host sees the firmware's real timing:
 * 115200 baud on the UART, 100 Hz joint states, the 250 ms host-silence stop. Options:
 *   --elf PATH --link PATH --start q0 q1 q2 q3 (the position the robot is parked at: written to the EEPROM,
 *   where the firmware reads it at power-on, and the steppers' true position) --seed N
 *   faults, as scara_firmware_emulator: --corrupt-rate F --drop-rate F --unplug-after S --unplug-for S
 *   --stall-after S --stall-for S
 * On SIGINT/SIGTERM it prints the real-time factor and the link's byte counts, removes the link and exits 0.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "avr_eeprom.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "scara_config.h"

#define JOINTS SCARA_JOINTS
#define CYCLES_PER_BYTE (16000000ULL * 10ULL / 115200ULL)
/* AVR cycles run between two services of the host's line and the signals (1 ms at 16 MHz): when the simulation
 * falls behind the wall clock it runs slice after slice without sleeping, and the host's bytes still reach the
 * line every millisecond of AVR time instead of waiting until the simulation has caught up. */
#define SLICE_CYCLES 16000ULL
/* The most lag behind the wall clock the simulation makes up by running faster than real time (0.1 s at
 * 16 MHz); beyond it the AVR's clock slips (as the PyBullet driver's realtime pacing does), so that after a
 * stall the robot never runs the host's commands faster than real time for more than this. */
#define MAX_LAG_CYCLES 1600000ULL

typedef struct {
    char port;
    int pin;
} pin_t;

/* The pin map of include/scara_config.h. */
static const pin_t STEP_PINS[JOINTS] = {{'F', 0}, {'F', 6}, {'L', 3}, {'A', 4}};
static const pin_t DIR_PINS[JOINTS] = {{'F', 1}, {'F', 7}, {'L', 1}, {'A', 6}};
static const pin_t SWITCH_PINS[JOINTS] = {{'E', 5}, {'J', 1}, {'D', 3}, {'E', 4}};
static const pin_t SUCTION_PIN = {'B', 4};
static const pin_t VACUUM_PIN = {'J', 0};

static const float STEPS_PER_UNIT[JOINTS] = SCARA_STEPS_PER_UNIT;
static const float SWITCH_POSITION[JOINTS] = SCARA_SWITCH_POSITION;

static volatile sig_atomic_t stopping;
static avr_t *avr;
static int32_t true_steps[JOINTS];
static int direction[JOINTS];
static int suction;
static int master = -1, slave = -1;
static int xon = 1;
static const char *link_path;
static double corrupt_rate, drop_rate;
static double unplug_after = -1, unplug_for = 1, stall_after = -1, stall_for = 1;
static int stalled;
static unsigned long bytes_to_host, bytes_from_host, corrupted, dropped;
static double slipped_s;
static uint8_t host_queue[4096];
static size_t queue_head, queue_tail;

static double wall(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

static avr_irq_t *pin_irq(pin_t pin)
{
    return avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(pin.port), pin.pin);
}

static void on_step(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    int joint = (int)(intptr_t)param;
    if (value)
        true_steps[joint] += direction[joint] ? 1 : -1;
}

static void on_direction(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    direction[(int)(intptr_t)param] = value != 0;
}

static void on_suction(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    suction = value != 0;
}

static void on_uart_byte(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (master < 0 || stalled)
        return;
    uint8_t byte = (uint8_t)value;
    if (drand48() < drop_rate) {
        dropped++;
        return;
    }
    if (drand48() < corrupt_rate / 40.0) { /* about one frame in 1/corrupt_rate: frames are ~40 bytes */
        byte ^= (uint8_t)(1u << (lrand48() % 8));
        corrupted++;
    }
    if (write(master, &byte, 1) == 1)
        bytes_to_host++;
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    (void)param;
    xon = 1;
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    if (value)
        xon = 0;
}

static void plug(void)
{
    struct termios raw;
    if (openpty(&master, &slave, NULL, NULL, NULL) != 0) {
        perror("scara_firmware_sim: openpty");
        exit(1);
    }
    cfmakeraw(&raw);
    tcgetattr(slave, &raw);
    cfmakeraw(&raw);
    tcsetattr(slave, TCSANOW, &raw);
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    char temporary[4096];
    snprintf(temporary, sizeof temporary, "%s.new", link_path);
    unlink(temporary);
    if (symlink(ttyname(slave), temporary) != 0 || rename(temporary, link_path) != 0) {
        perror("scara_firmware_sim: link");
        exit(1);
    }
    queue_head = queue_tail = 0;
    printf("firmware sim: %s -> %s\n", link_path, ttyname(slave));
    fflush(stdout);
}

static void unplug(void)
{
    unlink(link_path);
    if (master >= 0)
        close(master);
    if (slave >= 0)
        close(slave);
    master = slave = -1;
    printf("firmware sim: unplugged\n");
    fflush(stdout);
}

/* Host bytes from the pty into the line queue. */
static void read_from_host(void)
{
    if (master < 0)
        return;
    uint8_t buffer[256];
    ssize_t count;
    for (;;) {
        /* Only what the line's queue has room for: the rest waits in the pty, as in a real port's buffer. */
        size_t room = (queue_tail + sizeof host_queue - queue_head - 1) % sizeof host_queue;
        if (!stalled && room == 0)
            return;
        count = read(master, buffer, stalled || room > sizeof buffer ? sizeof buffer : room);
        if (count <= 0)
            return;
        if (stalled)
            continue;
        for (ssize_t i = 0; i < count; ++i) {
            host_queue[queue_head] = buffer[i];
            queue_head = (queue_head + 1) % sizeof host_queue;
        }
    }
}

/* One queued byte onto the AVR's RX line when the previous one has been on the wire for a byte time (10 bits
 * at 115200 baud), as a real line delivers them. */
static void line_to_avr(avr_irq_t *uart_input)
{
    static avr_cycle_count_t next_byte;
    if (queue_tail == queue_head || avr->cycle < next_byte || !xon)
        return;
    avr_raise_irq(uart_input, host_queue[queue_tail]);
    queue_tail = (queue_tail + 1) % sizeof host_queue;
    bytes_from_host++;
    next_byte = avr->cycle + CYCLES_PER_BYTE;
}

static void drive_inputs(void)
{
    for (int j = 0; j < JOINTS; ++j) {
        int32_t switch_steps = (int32_t)lroundf(SWITCH_POSITION[j] * STEPS_PER_UNIT[j]);
        avr_raise_irq(pin_irq(SWITCH_PINS[j]), true_steps[j] <= switch_steps ? 0 : 1); /* pressed reads 0 */
    }
    avr_raise_irq(pin_irq(VACUUM_PIN), suction ? 0 : 1);
}

static void on_signal(int signum)
{
    (void)signum;
    stopping = 1;
}

static void usage(void)
{
    fprintf(stderr, "usage: scara_firmware_sim --elf PATH --link PATH [--start q0 q1 q2 q3] [--seed N] "
                    "[--corrupt-rate F] [--drop-rate F] [--unplug-after S --unplug-for S] "
                    "[--stall-after S --stall-for S]\n");
    exit(2);
}

int main(int argc, char **argv)
{
    const char *elf = NULL;
    float start[JOINTS] = SCARA_PARK_POSITION;
    long seed = 0;
    for (int i = 1; i < argc; ++i) {
        const char *option = argv[i];
        if (!strcmp(option, "--elf") && i + 1 < argc) elf = argv[++i];
        else if (!strcmp(option, "--link") && i + 1 < argc) link_path = argv[++i];
        else if (!strcmp(option, "--start") && i + JOINTS < argc)
            for (int j = 0; j < JOINTS; ++j) start[j] = strtof(argv[++i], NULL);
        else if (!strcmp(option, "--seed") && i + 1 < argc) seed = strtol(argv[++i], NULL, 10);
        else if (!strcmp(option, "--corrupt-rate") && i + 1 < argc) corrupt_rate = strtod(argv[++i], NULL);
        else if (!strcmp(option, "--drop-rate") && i + 1 < argc) drop_rate = strtod(argv[++i], NULL);
        else if (!strcmp(option, "--unplug-after") && i + 1 < argc) unplug_after = strtod(argv[++i], NULL);
        else if (!strcmp(option, "--unplug-for") && i + 1 < argc) unplug_for = strtod(argv[++i], NULL);
        else if (!strcmp(option, "--stall-after") && i + 1 < argc) stall_after = strtod(argv[++i], NULL);
        else if (!strcmp(option, "--stall-for") && i + 1 < argc) stall_for = strtod(argv[++i], NULL);
        else usage();
    }
    if (!elf || !link_path)
        usage();
    srand48(seed);
    elf_firmware_t firmware;
    memset(&firmware, 0, sizeof firmware);
    if (elf_read_firmware(elf, &firmware) != 0) {
        fprintf(stderr, "scara_firmware_sim: cannot read %s\n", elf);
        return 1;
    }
    avr = avr_make_mcu_by_name("atmega2560");
    if (!avr) {
        fprintf(stderr, "scara_firmware_sim: simavr has no atmega2560\n");
        return 1;
    }
    avr_init(avr);
    avr_load_firmware(avr, &firmware);
    avr->frequency = 16000000;
    avr->log = LOG_WARNING;

    uint8_t eeprom[4 + 4 * JOINTS];
    uint32_t magic = SCARA_EEPROM_MAGIC;
    memcpy(eeprom, &magic, 4); /* both little-endian */
    for (int j = 0; j < JOINTS; ++j) {
        true_steps[j] = (int32_t)(start[j] * STEPS_PER_UNIT[j]);
        memcpy(eeprom + 4 + 4 * j, &true_steps[j], 4);
    }
    avr_eeprom_desc_t descriptor = {.ee = eeprom, .offset = 0, .size = sizeof eeprom};
    avr_ioctl(avr, AVR_IOCTL_EEPROM_SET, &descriptor);

    for (int j = 0; j < JOINTS; ++j) {
        avr_irq_register_notify(pin_irq(STEP_PINS[j]), on_step, (void *)(intptr_t)j);
        avr_irq_register_notify(pin_irq(DIR_PINS[j]), on_direction, (void *)(intptr_t)j);
    }
    avr_irq_register_notify(pin_irq(SUCTION_PIN), on_suction, NULL);
    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_t *uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_byte, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_xoff, NULL);

    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    plug();
    drive_inputs();
    double started = wall();
    int unplugged = 0;
    double last_report = 0.0;
    while (!stopping) {
        double elapsed = wall() - started;
        int want_unplugged = unplug_after >= 0 && elapsed >= unplug_after && elapsed < unplug_after + unplug_for;
        if (want_unplugged && !unplugged) {
            unplug();
            unplugged = 1;
        } else if (!want_unplugged && unplugged) {
            plug();
            unplugged = 0;
        }
        stalled = stall_after >= 0 && elapsed >= stall_after && elapsed < stall_after + stall_for;
        avr_cycle_count_t target = (avr_cycle_count_t)((elapsed - slipped_s) * avr->frequency);
        if (target > avr->cycle + MAX_LAG_CYCLES) {
            slipped_s += (double)(target - avr->cycle - MAX_LAG_CYCLES) / avr->frequency;
            target = avr->cycle + MAX_LAG_CYCLES;
        }
        avr_cycle_count_t slice_end = avr->cycle + SLICE_CYCLES < target ? avr->cycle + SLICE_CYCLES : target;
        while (avr->cycle < slice_end) {
            int state = avr_run(avr);
            if (state == cpu_Done || state == cpu_Crashed) {
                fprintf(stderr, "scara_firmware_sim: the AVR stopped (state %d)\n", state);
                unplug();
                return 1;
            }
            line_to_avr(uart_input);
            if ((avr->cycle & 0x3FFu) < 4u)
                drive_inputs();
        }
        read_from_host();
        drive_inputs();
        if (getenv("SCARA_SIM_DEBUG") && elapsed - last_report > 2.0) {
            last_report = elapsed;
            fprintf(stderr, "sim %.1f s: cycle/wall %.3f, slipped %.3f s, to host %lu, from host %lu, xon %d, "
                    "queued %zu\n", elapsed, (double)avr->cycle / avr->frequency / elapsed, slipped_s, bytes_to_host,
                    bytes_from_host, xon,
                    (queue_head + sizeof host_queue - queue_tail) % sizeof host_queue);
        }
        if (avr->cycle >= target)
            usleep(300);
    }
    double elapsed = wall() - started;
    printf("firmware sim: %.1f s, real-time factor %.3f, %.3f s slipped, %lu bytes to the host (%lu corrupted, "
           "%lu dropped), %lu from the host\n", elapsed, (double)avr->cycle / avr->frequency / elapsed, slipped_s,
           bytes_to_host, corrupted, dropped, bytes_from_host);
    unplug();
    return 0;
}
