// Bare-metal start for QEMU's mps2-an386 (Cortex-M4F): vector table, FPU on, .bss zeroed,
// static constructors, main, and exit through semihosting (QEMU -semihosting).
#include <stdint.h>

extern uint32_t __bss_start__[], __bss_end__[], __stack_top[];
extern void __libc_init_array(void);
extern int main(void);
void Reset_Handler(void);
void m4_exit(int code);

static void Fault_Handler(void) { m4_exit(3); }

__attribute__((section(".isr_vector"), used)) static const void* const vectors[16] = {
    __stack_top,
    (const void*)Reset_Handler,
    (const void*)Fault_Handler,
    (const void*)Fault_Handler,
    (const void*)Fault_Handler,
    (const void*)Fault_Handler,
    (const void*)Fault_Handler,
};

static int semihost(int op, const void* arg) {
  register int r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void m4_puts(const char* text) { semihost(0x04, text); }  // SYS_WRITE0

void m4_exit(int code) {
  // SYS_EXIT_EXTENDED (0x20): ADP_Stopped_ApplicationExit with the exit code.
  const uint32_t block[2] = {0x20026u, (uint32_t)code};
  semihost(0x20, block);
  for (;;) {
  }
}

void Reset_Handler(void) {
  volatile uint32_t* cpacr = (volatile uint32_t*)0xE000ED88u;
  *cpacr |= 0xFu << 20;  // CP10, CP11: full access to the FPU
  __asm__ volatile("dsb\n isb");
  for (uint32_t* p = __bss_start__; p < __bss_end__; ++p) *p = 0;
  __libc_init_array();
  m4_exit(main());
}
