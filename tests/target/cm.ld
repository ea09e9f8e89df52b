/* MPS2 AN385/AN386 under QEMU: 4 MiB code at 0 (writable in QEMU), 4 MiB RAM.
 * A program may cap the code size with -Wl,--defsym=__flash_bytes=N (the link then fails
 * when the image does not fit, as on a part with that much flash) and size the stack
 * region with -Wl,--defsym=__stack_bytes=N (default 64 KiB; cm_startup.c paints it, and
 * the link fails when .bss reaches into it). */
__flash_len = DEFINED(__flash_bytes) ? __flash_bytes : 4M;
__stack_len = DEFINED(__stack_bytes) ? __stack_bytes : 64K;
MEMORY
{
    FLASH (rwx) : ORIGIN = 0x00000000, LENGTH = __flash_len
    RAM (rwx)   : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(reset_handler)
SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    .data : { *(.data*) . = ALIGN(8); } > FLASH
    __flash_end = .;
    .bss (NOLOAD) : {
        . = ALIGN(8);
        __bss_start__ = .;
        *(.bss*) *(COMMON)
        . = ALIGN(8);
        __bss_end__ = .;
    } > RAM
    . = ALIGN(8);
    end = .;
    __end__ = .;
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
    __stack_limit = __stack_top - __stack_len;
    ASSERT(__bss_end__ <= __stack_limit, "cm.ld: .bss reaches into the stack region")
}
