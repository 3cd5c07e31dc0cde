/* Firmware in the loop: run an ATmega2560 ELF in simavr with UART0 on a pseudo-terminal.
 *
 *   simavr_uart_pty FIRMWARE.elf LINK_PATH
 *
 * Creates a pty, symlinks its slave to LINK_PATH (what serial_node opens as its ~port), and runs
 * the firmware at 16 MHz throttled to wall-clock time, so millis() and the rosserial timeouts
 * are real seconds. SIGUSR1 resets the MCU (the device restarts and must be re-synchronised);
 * SIGTERM/SIGINT end the run and remove the symlink. Written for diffbot (simavr's own
 * uart_pty part uses a fixed /tmp path, which parallel test runs would share).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"
#include "avr_uart.h"

static volatile sig_atomic_t stop_requested = 0;
static volatile sig_atomic_t reset_requested = 0;
static int pty_master = -1;
static int uart_xon = 1;
static uint8_t tx_buf[4096];
static size_t tx_len = 0;

static void on_stop(int sig) { (void)sig; stop_requested = 1; }
static void on_reset(int sig) { (void)sig; reset_requested = 1; }

static void flush_tx(void) {
  size_t done = 0;
  while (done < tx_len) {
    ssize_t n = write(pty_master, tx_buf + done, tx_len - done);
    if (n <= 0) break;  /* nobody reading and the pty buffer full: a UART drops bytes too */
    done += (size_t)n;
  }
  tx_len = 0;
}

static void uart_out_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)param;
  if (tx_len == sizeof(tx_buf)) flush_tx();
  tx_buf[tx_len++] = (uint8_t)value;
}

static void xon_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value; (void)param;
  uart_xon = 1;
}

static void xoff_hook(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq; (void)value; (void)param;
  uart_xon = 0;
}

static double wall_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: %s FIRMWARE.elf LINK_PATH\n", argv[0]);
    return 2;
  }
  const char *elf = argv[1], *link_path = argv[2];
  elf_firmware_t fw;
  memset(&fw, 0, sizeof(fw));
  if (elf_read_firmware(elf, &fw) != 0) {
    fprintf(stderr, "simavr_uart_pty: cannot read %s\n", elf);
    return 1;
  }
  avr_t *avr = avr_make_mcu_by_name("atmega2560");
  if (!avr) {
    fprintf(stderr, "simavr_uart_pty: no atmega2560 core\n");
    return 1;
  }
  avr_init(avr);
  avr->frequency = 16000000;
  avr_load_firmware(avr, &fw);
  avr->log = LOG_ERROR;

  pty_master = posix_openpt(O_RDWR | O_NOCTTY);
  if (pty_master < 0 || grantpt(pty_master) || unlockpt(pty_master)) {
    perror("simavr_uart_pty: pty");
    return 1;
  }
  struct termios tio;
  tcgetattr(pty_master, &tio);
  cfmakeraw(&tio);
  tcsetattr(pty_master, TCSANOW, &tio);
  fcntl(pty_master, F_SETFL, fcntl(pty_master, F_GETFL) | O_NONBLOCK);
  const char *slave = ptsname(pty_master);
  /* keep a slave fd open so the master never sees a hang-up between host connections */
  int slave_fd = open(slave, O_RDWR | O_NOCTTY);
  if (slave_fd >= 0) {
    tcgetattr(slave_fd, &tio);
    cfmakeraw(&tio);
    tcsetattr(slave_fd, TCSANOW, &tio);
  }
  char tmp[4096];
  snprintf(tmp, sizeof(tmp), "%s.tmp%d", link_path, (int)getpid());
  unlink(tmp);
  if (symlink(slave, tmp) != 0 || rename(tmp, link_path) != 0) {
    perror("simavr_uart_pty: symlink");
    return 1;
  }
  fprintf(stderr, "simavr_uart_pty: %s on UART0: %s -> %s\n", elf, link_path, slave);

  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~AVR_UART_FLAG_STDIO;
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  avr_irq_t *uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          uart_out_hook, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          xon_hook, NULL);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          xoff_hook, NULL);

  struct sigaction sa;
  memset(&sa, 0, sizeof(sa));
  sa.sa_handler = on_stop;
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGINT, &sa, NULL);
  sa.sa_handler = on_reset;
  sigaction(SIGUSR1, &sa, NULL);

  uint8_t rx_buf[1024];
  size_t rx_len = 0, rx_pos = 0;
  const double start = wall_now();
  const avr_cycle_count_t slice = 1600;  /* 100 us of MCU time between I/O polls */
  avr_cycle_count_t next_io = avr->cycle + slice, cycle_base = avr->cycle;
  double time_base = start;
  int state = cpu_Running;
  while (!stop_requested && state != cpu_Done && state != cpu_Crashed) {
    if (reset_requested) {
      reset_requested = 0;
      avr_reset(avr);
      cycle_base = avr->cycle;
      next_io = avr->cycle + slice;
      time_base = wall_now();
      rx_len = rx_pos = 0;
      fprintf(stderr, "simavr_uart_pty: MCU reset\n");
    }
    state = avr_run(avr);
    if (avr->cycle < next_io) continue;
    next_io = avr->cycle + slice;
    flush_tx();
    if (rx_pos == rx_len) {
      ssize_t n = read(pty_master, rx_buf, sizeof(rx_buf));
      rx_len = n > 0 ? (size_t)n : 0;
      rx_pos = 0;
    }
    /* one byte per poll at most keeps the UART's own fifo from overflowing */
    if (rx_pos < rx_len && uart_xon) avr_raise_irq(uart_in, rx_buf[rx_pos++]);
    /* throttle to wall-clock time */
    double mcu_time = (double)(avr->cycle - cycle_base) / avr->frequency;
    double ahead = mcu_time - (wall_now() - time_base);
    if (ahead > 0.002) {
      struct timespec ts = {0, (long)(ahead * 1e9)};
      nanosleep(&ts, NULL);
    }
  }
  flush_tx();
  unlink(link_path);
  fprintf(stderr, "simavr_uart_pty: stopped (state %d)\n", state);
  return 0;
}
