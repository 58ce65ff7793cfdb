/* A CPU-bound brickOS program for `rcx-emu bench` (row brickos-user):
 * "busy" on the LCD, then integer arithmetic (multiply, shift, xor, add)
 * in a loop that never waits, so the program task uses every time slice
 * brickOS gives it. Written for rcx-emu. */
#include <conio.h>

volatile unsigned int sink;

int main(int argc, char **argv) {
  unsigned int a = 1, b = 0, i;
  cputs("busy");
  for (;;) {
    for (i = 0; i < 1000; i++) {
      b += a * i;
      a ^= b >> 3;
    }
    sink = b;
  }
  return 0;
}
