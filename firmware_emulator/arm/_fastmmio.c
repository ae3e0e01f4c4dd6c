/* The emulated LPC2294's polled registers answered in C (firmware_emulator/arm/bus.py).
 *
 * A peripheral page with registers a driver spins on is unicorn MMIO with fm_read and
 * fm_write as its callbacks. The Python model owns the semantics: it keeps each such
 * register's value in the page's words[] (pushed whenever it may change), and the C side
 * answers only what needs no model: a mirrored register's read (UART LSR, IOPIN,
 * VICVectAddr), SPI0's status and data reads (the SPIF handshake: reading S0SPSR, then
 * S0SPDR, clears SPIF, UM10114) and the S0SPDR writes whose received bytes the model queued
 * because they do not depend on what is sent (the rest of an RDATAC conversion), PCON's
 * idle request (the slice ends, the model sees the
 * flag after it), T0IR's write-one-to-clear, and VICVectAddr's end of interrupt (counted in
 * the flag word: the model pops its priority stack that many times). Anything else goes to the model's Python callbacks. The pages are MMIO,
 * not RAM with memory hooks, because stock unicorn 2.1 sends every guest load and store
 * through its slow path as soon as one UC_HOOK_MEM_READ or WRITE exists. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define FM_PAGE_WORDS 1024u /* a 4 KiB peripheral page */

typedef uint64_t (*fm_read_fn)(void *uc, uint64_t offset, unsigned size, void *user_data);
typedef void (*fm_write_fn)(void *uc, uint64_t offset, unsigned size, uint64_t value,
                            void *user_data);
typedef int (*fm_stop_fn)(void *uc);

/* What a word's read or write does (read_kind[], write_kind[]). */
enum { FM_SLOW = 0, FM_MIRROR = 1, FM_SPI_STATUS = 2, FM_SPI_DATA = 3 };
enum { FM_W_SLOW = 0, FM_W_IDLE = 1, FM_W_CLEAR = 2, FM_W_COUNT = 3, FM_W_SPI_DATA = 4 };

/* SPI0's words (firmware_emulator/arm/spi.py, the same indexes) */
#define FM_SPSR_W 1u  /* S0SPSR: SPIF (bit 7) */
#define FM_SPDR_W 2u  /* S0SPDR: the byte received */
#define FM_QPOS_W 9u  /* the queued bytes: the next one's index, */
#define FM_QEND_W 10u /* their count, */
#define FM_QBUF_W 11u /* and the bytes, one a word */

/* Shared with Python (ctypes.Structure in bus.py, same layout). */
typedef struct {
    uint32_t words[FM_PAGE_WORDS];     /* the registers' values the model pushed */
    uint8_t read_kind[FM_PAGE_WORDS];
    uint8_t write_kind[FM_PAGE_WORDS];
    fm_read_fn slow_read;              /* the model's callbacks for everything else */
    fm_write_fn slow_write;
    fm_stop_fn stop;                   /* uc_emu_stop */
    uint32_t flag_w;                   /* SPI0: S0SPSR read since the transfer; SYSCON:
                                        * idle requested; VIC: ends of interrupt */
    uint32_t pad;
    uint64_t fast_accesses;            /* accesses answered here */
} fm_page_t;

uint64_t fm_read(void *uc, uint64_t offset, unsigned size, void *user_data);
void fm_write(void *uc, uint64_t offset, unsigned size, uint64_t value, void *user_data);
int fm_guard_hit(const uint32_t *now, const uint32_t *before, size_t n_words, uint32_t fill);
int fm_slice_end(const void *sram, void *next_snapshot, size_t size, const uint32_t *guard_now,
                 const uint32_t *guard_before, size_t guard_words, uint32_t fill);

uint64_t fm_read(void *uc, uint64_t offset, unsigned size, void *user_data)
{
    fm_page_t *page = (fm_page_t *)user_data;
    uint64_t w = offset >> 2;
    if (w >= FM_PAGE_WORDS) {
        return page->slow_read(uc, offset, size, NULL);
    }
    uint8_t kind = page->read_kind[w];
    if (kind != FM_MIRROR && (offset & 3u) != 0u) {
        kind = FM_SLOW; /* a register's other bytes: the model's (it has none there) */
    }
    switch (kind) {
    case FM_MIRROR:
        break;
    case FM_SPI_STATUS:
        page->words[page->flag_w] = 1u;
        break;
    case FM_SPI_DATA:
        if (page->words[page->flag_w] != 0u) {
            page->words[FM_SPSR_W] = 0u;
        }
        break;
    default:
        return page->slow_read(uc, offset, size, NULL);
    }
    page->fast_accesses++;
    /* the bytes of the word a narrower load asks for (the chip is little-endian) */
    uint32_t v = page->words[w] >> (8u * (unsigned)(offset & 3u));
    return size >= 4u ? v : v & ((1u << (8u * size)) - 1u);
}

void fm_write(void *uc, uint64_t offset, unsigned size, uint64_t value, void *user_data)
{
    fm_page_t *page = (fm_page_t *)user_data;
    uint64_t w = offset >> 2;
    if (w < FM_PAGE_WORDS && (offset & 3u) == 0u) {
        switch (page->write_kind[w]) {
        case FM_W_IDLE:
            if ((value & 3u) == 1u) { /* PCON.IDL alone: the core sleeps */
                page->words[page->flag_w] = 1u;
                page->fast_accesses++;
                (void)page->stop(uc);
                return;
            }
            break;
        case FM_W_CLEAR:
            page->words[w] &= ~(uint32_t)value;
            page->fast_accesses++;
            return;
        case FM_W_COUNT:
            page->words[page->flag_w]++;
            page->fast_accesses++;
            return;
        case FM_W_SPI_DATA: {
            uint32_t pos = page->words[FM_QPOS_W];
            if (pos < page->words[FM_QEND_W]) { /* a transfer: the queued byte comes in */
                page->words[FM_SPDR_W] = page->words[FM_QBUF_W + pos];
                page->words[FM_QPOS_W] = pos + 1u;
                page->words[FM_SPSR_W] = 0x80u;
                page->words[page->flag_w] = 0u;
                page->fast_accesses++;
                return;
            }
            break;
        }
        default:
            break;
        }
    }
    page->slow_write(uc, offset, size, value, NULL);
}

/* The stack guard after a slice: nonzero when a word of it changed since the slice's
 * snapshot to anything but the start-up code's fill. */
int fm_guard_hit(const uint32_t *now, const uint32_t *before, size_t n_words, uint32_t fill)
{
    for (size_t i = 0; i < n_words; ++i) {
        if (now[i] != before[i] && now[i] != fill) {
            return 1;
        }
    }
    return 0;
}

/* After a slice: the stack guard's check, and when it passed, SRAM copied as the next slice's
 * starting state (for an exact replay should that one fault): one call instead of two. */
int fm_slice_end(const void *sram, void *next_snapshot, size_t size, const uint32_t *guard_now,
                 const uint32_t *guard_before, size_t guard_words, uint32_t fill)
{
    if (fm_guard_hit(guard_now, guard_before, guard_words, fill) != 0) {
        return 1;
    }
    memcpy(next_snapshot, sram, size);
    return 0;
}
