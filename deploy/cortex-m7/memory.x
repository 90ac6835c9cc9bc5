/* QEMU mps2-an500 (Arm AN500, Cortex-M7): ZBT SSRAM1 at 0x0000_0000 (4 MiB, holds the
   vector table and executes code) and ZBT SSRAM2&3 at 0x2000_0000 (4 MiB). QEMU models both
   as RAM; we use them as flash and RAM.

   The regions are hard ceilings, twice and four times the deployment targets (64 KiB flash,
   16 KiB RAM): a firmware that outgrows them fails to link. The targets themselves are checked
   against the measured figures (ELF sections, stack high-water mark) by .ci/deploy.sh, which
   reports by how much they are met or missed. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 128K
  RAM   : ORIGIN = 0x20000000, LENGTH = 64K
}
