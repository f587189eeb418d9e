/* BBC micro:bit v1 (nRF51822) as QEMU's `-machine microbit` models it: Cortex-M0, 256 KiB flash,
   16 KiB RAM. A larger RAM here would put the initial stack pointer outside RAM (QEMU locks up). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   : ORIGIN = 0x20000000, LENGTH = 16K
}
