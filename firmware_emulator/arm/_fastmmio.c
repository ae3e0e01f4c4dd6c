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

/* One instruction slice in one call (per slice from Python: a ctypes call costs about a
 * microsecond): the IRQ entry's registers if one is due, SRAM's snapshot (or the one taken
 * when the last slice ended), the registers' (uc_context_save), uc_emu_start, PC and CPSR
 * if the core went idle, then the stack guard's check and, when it passed, the next slice's
 * snapshot. Shared with Python (cpu.py's _Run, same layout). */
typedef int (*fm_ctx_save_fn)(void *uc, void *ctx);
typedef int (*fm_batch_fn)(void *uc, int *regs, void **vals, int count);
typedef int (*fm_emu_start_fn)(void *uc, uint64_t begin, uint64_t until, uint64_t timeout,
                               size_t count);

typedef struct {
    void *uc;
    void *ctx;
    fm_ctx_save_fn context_save;
    fm_emu_start_fn emu_start;
    uint8_t *sram;
    uint8_t *snap[2];    /* snap[cur]: SRAM as the slice began */
    size_t sram_size;
    size_t guard_off;    /* the stack guard in SRAM */
    size_t guard_words;
    uint32_t fill;       /* the start-up code's fill of it */
    uint32_t cur;
    uint32_t next_ready; /* snap[cur ^ 1] is SRAM now (taken when the last slice ended) */
    uint32_t guard_hit;  /* the slice changed the guard */
    fm_batch_fn reg_write_batch;
    fm_batch_fn reg_read_batch;
    int *irq_regs;       /* the IRQ entry's registers (CPSR, SPSR, LR, PC) and values */
    void **irq_vals;
    int *pc_regs;        /* PC and CPSR, read after an idle slice */
    void **pc_vals;
    const uint32_t *idle_flag; /* SYSCON's flag word: PCON.IDL was written */
    uint32_t irq;        /* enter the IRQ before the slice */
    uint32_t pc_read;    /* PC and CPSR were read after it */
} fm_run_t;

int fm_run(fm_run_t *r, uint64_t begin, uint64_t count);

int fm_run(fm_run_t *r, uint64_t begin, uint64_t count)
{
    if (r->next_ready != 0u) {
        r->cur ^= 1u;
        r->next_ready = 0u;
    } else {
        memcpy(r->snap[r->cur], r->sram, r->sram_size);
    }
    if (r->irq != 0u) {
        r->irq = 0u;
        if (r->reg_write_batch(r->uc, r->irq_regs, r->irq_vals, 4) != 0) {
            return -1;
        }
    }
    if (r->context_save(r->uc, r->ctx) != 0) {
        return -1;
    }
    int status = r->emu_start(r->uc, begin, 0xFFFFFFFFu, 0u, (size_t)count);
    r->pc_read = 0u;
    if (r->idle_flag != NULL && *r->idle_flag != 0u
        && r->reg_read_batch(r->uc, r->pc_regs, r->pc_vals, 2) == 0) {
        r->pc_read = 1u;
    }
    uint32_t now[1];
    r->guard_hit = 0u;
    for (size_t i = 0; i < r->guard_words; ++i) {
        uint32_t before;
        memcpy(now, r->sram + r->guard_off + 4u * i, 4u);
        memcpy(&before, r->snap[r->cur] + r->guard_off + 4u * i, 4u);
        if (now[0] != before && now[0] != r->fill) {
            r->guard_hit = 1u;
            break;
        }
    }
    if (r->guard_hit == 0u) {
        memcpy(r->snap[r->cur ^ 1u], r->sram, r->sram_size);
        r->next_ready = 1u;
    }
    return status;
}
