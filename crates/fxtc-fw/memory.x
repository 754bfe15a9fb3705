/* mps2-an386 (Cortex-M4F): 4 MiB code SRAM at 0, 4 MiB data SRAM at 0x20000000. The
   example budgets 64 KiB of flash and 8 KiB of RAM; scripts/firmware.sh checks the sizes. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM : ORIGIN = 0x20000000, LENGTH = 4M
}
