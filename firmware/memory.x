/* Arm MPS2 AN386 (Cortex-M4, as qemu-system-arm -machine mps2-an386 models it): 4 MB of
   SSRAM for code at 0x0 (the "flash" here) and 4 MB of SSRAM for data at 0x20000000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}
