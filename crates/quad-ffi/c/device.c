/*
 * Bare-metal support for closed_loop.c on QEMU mps2-an386 (Cortex-M4F):
 * the vector table, a reset handler that enables the FPU, zeroes .bss and
 * calls main, and output and exit through Arm semihosting (SYS_WRITE0,
 * SYS_EXIT). No C library: memcpy and memset come from the Rust static
 * library (compiler_builtins), the few floating-point functions from the
 * FPU (vsqrt, vabs).
 */
#include <stdint.h>

extern int main(void);
extern uint32_t _stack_top, _sbss, _ebss, _sdata, _edata, _sidata;

static int semihost(int op, const void *arg) {
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void device_puts(const char *s) { semihost(0x04 /* SYS_WRITE0 */, s); }

void device_put_hex(uint32_t v) {
    char buf[11] = "0x";
    for (int i = 0; i < 8; i++) buf[2 + i] = "0123456789abcdef"[(v >> (28 - 4 * i)) & 0xf];
    buf[10] = 0;
    device_puts(buf);
}

void device_put_uint(uint32_t v) {
    char buf[11];
    int i = 10;
    buf[i] = 0;
    do {
        buf[--i] = (char)('0' + v % 10);
        v /= 10;
    } while (v != 0);
    device_puts(&buf[i]);
}

void device_exit(int status) {
    /* On AArch32, SYS_EXIT takes the reason itself: QEMU exits with 0 for
     * ADP_Stopped_ApplicationExit and 1 for any other (RunTimeErrorUnknown). */
    uintptr_t reason = status == 0 ? 0x20026 : 0x20023;
    semihost(0x18 /* SYS_EXIT */, (const void *)reason);
    for (;;) {
    }
}

static void fault(void) {
    device_puts("HARD FAULT (a Rust panic is a permanent undefined instruction)\n");
    device_exit(1);
}

void reset(void) {
    /* Full access to the coprocessors CP10 and CP11 (the FPU). */
    *(volatile uint32_t *)0xE000ED88 |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb");
    for (uint32_t *p = &_sdata, *q = &_sidata; p < &_edata;) *p++ = *q++;
    for (uint32_t *p = &_sbss; p < &_ebss;) *p++ = 0;
    device_exit(main());
}

__attribute__((section(".vectors"), used)) static const void *const vectors[16] = {
    &_stack_top, reset, fault, fault, fault, fault, fault,
};
