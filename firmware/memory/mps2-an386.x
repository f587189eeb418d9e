/* Arm MPS2 with the AN386 image as QEMU's `-machine mps2-an386` models it: Cortex-M4F,
   code memory at 0x0 (256 KiB used here), 64 KiB of SRAM at 0x20000000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   : ORIGIN = 0x20000000, LENGTH = 64K
}
