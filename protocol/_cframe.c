/* protocol._cframe: the frame hot paths of protocol.framing in C, for CPython.
 *
 * The codec itself is the firmware's C protocol library (firmware/protocol/: the generated
 * payload codec and field descriptors, CRC, COBS, frame encoder), compiled into this module
 * as one translation unit so the compiler can inline across it: there is no second codec
 * here, only the glue between Python message tuples and the library's C structs. Anything
 * the fast paths do not cover (text messages, values that do not fit, unknown or malformed
 * frames, another version) goes back to the pure-Python code, which decides every such case,
 * errors included, exactly as it does without this module.
 *
 * Built by `python -m protocol.cbuild` with the ziglang package's clang; optional at run
 * time (protocol.framing falls back to pure Python when it is missing).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>

#include "gp_crc.c"
#include "gp_cobs.c"
#include "gp_frame.c"
#include "generated/gp_messages.c"

/* ---- the message table: Python class <-> C descriptor --------------------------------- */

typedef struct {
    PyTypeObject *cls;          /* the message class (a tuple subclass); NULL: not registered */
    const gp_msg_desc_t *desc;
    int numeric;                /* no text field: the fast paths take it */
} entry_t;

static entry_t by_id[256];
static PyTypeObject *frame_cls;      /* protocol.framing.Frame */
static PyObject *encode_general;     /* protocol.framing._encode_general(msg, seq, flags, v) */
static PyTypeObject *unknown_cls;    /* protocol.UnknownMessageError */

/* The entry of a message class (a few pointer compares: the table has ~23 ids). */
static const entry_t *lookup_cls(PyTypeObject *cls)
{
    static const entry_t *last;  /* senders repeat one type: try it first */
    if (last != NULL && last->cls == cls) {
        return last;
    }
    for (int i = 0; i < 256; i++) {
        if (by_id[i].cls == cls) {
            last = &by_id[i];
            return last;
        }
    }
    return NULL;
}

/* One Python int into the struct field of desc f. 0: done; 1: does not fit or is not an
 * int (the caller falls back to Python, which raises the EncodeError); -1: error set. */
static int put_field(const gp_field_desc_t *f, PyObject *v, char *base)
{
    if (!PyLong_Check(v)) {
        return 1;
    }
    int overflow = 0;
    long long x = PyLong_AsLongLongAndOverflow(v, &overflow);
    if (overflow != 0) {
        return 1;
    }
    if (x == -1 && PyErr_Occurred()) {
        return -1;
    }
    char *p = base + f->offset;
    switch (f->kind) {
    case GP_FIELD_U8:
        if (x < 0 || x > 0xFF) return 1;
        *(uint8_t *)p = (uint8_t)x;
        return 0;
    case GP_FIELD_I8:
        if (x < -0x80 || x > 0x7F) return 1;
        *(int8_t *)p = (int8_t)x;
        return 0;
    case GP_FIELD_U16:
        if (x < 0 || x > 0xFFFF) return 1;
        *(uint16_t *)p = (uint16_t)x;
        return 0;
    case GP_FIELD_I16:
        if (x < -0x8000 || x > 0x7FFF) return 1;
        *(int16_t *)p = (int16_t)x;
        return 0;
    case GP_FIELD_U32:
        if (x < 0 || x > 0xFFFFFFFFLL) return 1;
        *(uint32_t *)p = (uint32_t)x;
        return 0;
    case GP_FIELD_I32:
        if (x < -0x80000000LL || x > 0x7FFFFFFFLL) return 1;
        *(int32_t *)p = (int32_t)x;
        return 0;
    default:
        return 1;
    }
}

/* The wire bytes of msg, or NULL with *fallback = 1 when Python must do it. */
static PyObject *encode_fast(PyObject *msg, long long seq, long long flags, int *fallback)
{
    *fallback = 1;
    if (seq < 0 || seq > 0xFF || flags < 0 || flags > 0xFF) {
        return NULL;
    }
    const entry_t *e = lookup_cls(Py_TYPE(msg));
    if (e == NULL || !e->numeric) {
        return NULL;
    }
    const gp_msg_desc_t *d = e->desc;
    if (PyTuple_GET_SIZE(msg) != d->field_count) {
        return NULL;  /* a tuple.__new__ of the wrong length: Python reports it */
    }
    gp_message_t m;
    char *base = (char *)&m;
    for (Py_ssize_t i = 0; i < d->field_count; i++) {
        int rc = put_field(&d->fields[i], PyTuple_GET_ITEM(msg, i), base);
        if (rc != 0) {
            if (rc < 0) {
                *fallback = 0;
            }
            return NULL;
        }
    }
    uint8_t out[GP_MAX_WIRE];
    size_t n = gp_frame_encode_msg(d->msg_id, (uint8_t)seq, (uint8_t)flags, &m, out);
    if (n == 0u) {
        return NULL;
    }
    *fallback = 0;
    return PyBytes_FromStringAndSize((const char *)out, (Py_ssize_t)n);
}

static PyObject *encode_slow(PyObject *msg, PyObject *seq, PyObject *flags)
{
    static PyObject *major;
    if (major == NULL && (major = PyLong_FromLong(GP_PROTOCOL_MAJOR)) == NULL) {
        return NULL;
    }
    PyObject *args[4] = {msg, seq, flags, major};
    return PyObject_Vectorcall(encode_general, args, 4, NULL);
}

/* ---- Encoder: protocol.FrameEncoder's state and encode() ------------------------------ */

typedef struct {
    PyObject_HEAD
    long long seq;
    long long frames;
    long long bytes;
} Encoder;

static int Encoder_init(Encoder *self, PyObject *args, PyObject *kwds)
{
    static char *names[] = {"seq", NULL};
    PyObject *seq = NULL;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "|O:FrameEncoder", names, &seq)) {
        return -1;
    }
    self->seq = 0;
    if (seq != NULL) {
        PyObject *mask = PyLong_FromLong(0xFF);
        PyObject *v = mask != NULL ? PyNumber_And(seq, mask) : NULL;  /* seq & 0xFF */
        Py_XDECREF(mask);
        if (v == NULL) {
            return -1;
        }
        self->seq = PyLong_AsLongLong(v);
        Py_DECREF(v);
    }
    self->frames = 0;
    self->bytes = 0;
    return 0;
}

static PyObject *Encoder_encode(Encoder *self, PyObject *const *args, Py_ssize_t nargs,
                                PyObject *kwnames)
{
    PyObject *msg = nargs > 0 ? args[0] : NULL;
    PyObject *flags = nargs > 1 ? args[1] : NULL;
    if (nargs > 2) {
        PyErr_SetString(PyExc_TypeError, "encode() takes at most 2 arguments");
        return NULL;
    }
    if (kwnames != NULL) {
        for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(kwnames); i++) {
            PyObject *k = PyTuple_GET_ITEM(kwnames, i);
            PyObject *v = args[nargs + i];
            if (msg == NULL && PyUnicode_CompareWithASCIIString(k, "msg") == 0) {
                msg = v;
            } else if (flags == NULL && PyUnicode_CompareWithASCIIString(k, "flags") == 0) {
                flags = v;
            } else {
                PyErr_Format(PyExc_TypeError, "encode() got an unexpected keyword argument %R",
                             k);
                return NULL;
            }
        }
    }
    if (msg == NULL) {
        PyErr_SetString(PyExc_TypeError, "encode() missing required argument 'msg'");
        return NULL;
    }
    long long fl = 0;
    int fallback = 1;
    PyObject *data = NULL;
    if (flags == NULL || PyLong_Check(flags)) {
        int overflow = 0;
        fl = flags == NULL ? 0 : PyLong_AsLongLongAndOverflow(flags, &overflow);
        if (overflow != 0) {
            fl = -1;
        }
        data = encode_fast(msg, self->seq, fl, &fallback);
        if (data == NULL && !fallback) {
            return NULL;
        }
    }
    if (data == NULL) {
        PyObject *s = PyLong_FromLongLong(self->seq);
        if (s == NULL) {
            return NULL;
        }
        PyObject *zero = NULL;
        if (flags == NULL && (zero = PyLong_FromLong(0)) == NULL) {
            Py_DECREF(s);
            return NULL;
        }
        data = encode_slow(msg, s, flags != NULL ? flags : zero);
        Py_DECREF(s);
        Py_XDECREF(zero);
        if (data == NULL) {
            return NULL;
        }
    }
    self->seq = (self->seq + 1) & 0xFF;
    self->frames += 1;
    self->bytes += PyBytes_GET_SIZE(data);
    return data;
}

static PyMethodDef Encoder_methods[] = {
    {"encode", (PyCFunction)(void (*)(void))Encoder_encode, METH_FASTCALL | METH_KEYWORDS,
     "encode(msg, flags=0) -> bytes: the next frame, numbered and counted."},
    {NULL, NULL, 0, NULL},
};

static PyMemberDef Encoder_members[] = {
    {"seq", T_LONGLONG, offsetof(Encoder, seq), 0, "sequence number of the next frame"},
    {"frames", T_LONGLONG, offsetof(Encoder, frames), 0, "frames encoded"},
    {"bytes", T_LONGLONG, offsetof(Encoder, bytes), 0, "wire bytes encoded"},
    {NULL, 0, 0, 0, NULL},
};

static PyTypeObject EncoderType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "protocol._cframe.Encoder",
    .tp_basicsize = sizeof(Encoder),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_BASETYPE,
    .tp_doc = "protocol.FrameEncoder's C base: seq, frames, bytes and encode().",
    .tp_methods = Encoder_methods,
    .tp_members = Encoder_members,
    .tp_init = (initproc)Encoder_init,
    .tp_new = PyType_GenericNew,
};

/* encode(msg, seq, flags) -> bytes or None (None: take the Python path). */
static PyObject *mod_encode(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "encode(msg, seq, flags)");
        return NULL;
    }
    if (!PyLong_Check(args[1]) || !PyLong_Check(args[2])) {
        Py_RETURN_NONE;
    }
    int o1 = 0, o2 = 0;
    long long seq = PyLong_AsLongLongAndOverflow(args[1], &o1);
    long long fl = PyLong_AsLongLongAndOverflow(args[2], &o2);
    if (o1 || o2) {
        Py_RETURN_NONE;
    }
    int fallback = 1;
    PyObject *data = encode_fast(args[0], seq, fl, &fallback);
    if (data == NULL && fallback) {
        Py_RETURN_NONE;
    }
    return data;
}

/* ---- decoding: StreamDecoder.feed's split loop ---------------------------------------- */

/* A new instance of tuple subclass cls holding items (references stolen). */
static PyObject *new_tuple_of(PyTypeObject *cls, PyObject **items, Py_ssize_t n)
{
    PyObject *t = cls->tp_alloc(cls, n);
    if (t == NULL) {
        for (Py_ssize_t i = 0; i < n; i++) {
            Py_XDECREF(items[i]);
        }
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyTuple_SET_ITEM(t, i, items[i]);
    }
    return t;
}

static PyObject *get_field(const gp_field_desc_t *f, const char *base)
{
    const char *p = base + f->offset;
    switch (f->kind) {
    case GP_FIELD_U8: return PyLong_FromLong(*(const uint8_t *)p);
    case GP_FIELD_I8: return PyLong_FromLong(*(const int8_t *)p);
    case GP_FIELD_U16: return PyLong_FromLong(*(const uint16_t *)p);
    case GP_FIELD_I16: return PyLong_FromLong(*(const int16_t *)p);
    case GP_FIELD_U32: return PyLong_FromUnsignedLong(*(const uint32_t *)p);
    case GP_FIELD_I32: return PyLong_FromLong(*(const int32_t *)p);
    default:
        PyErr_SetString(PyExc_SystemError, "_cframe: text field on the fast path");
        return NULL;
    }
}

/* The Frame of one run (encoded: its COBS bytes, n of them), or Py_None (borrowed) when the
 * run is not a valid frame of a numeric message of exactly this version's size. */
static PyObject *decode_fast(const uint8_t *encoded, Py_ssize_t n, PyObject *part)
{
    uint8_t raw[GP_MAX_ENCODED];
    if (n > (Py_ssize_t)GP_MAX_ENCODED) {
        return Py_None;
    }
    int32_t len = gp_cobs_decode(encoded, (size_t)n, raw);
    if (len < (int32_t)GP_MIN_RAW) {
        return Py_None;
    }
    const entry_t *e = &by_id[raw[1]];
    if (e->cls == NULL || !e->numeric) {
        return Py_None;
    }
    const gp_msg_desc_t *d = e->desc;
    if (len != (int32_t)d->size + (int32_t)GP_MIN_RAW || raw[4] != d->size ||
        raw[0] != GP_PROTOCOL_MAJOR ||
        gp_crc16(raw, (size_t)len - 2u) != (uint16_t)(raw[len - 2] | (raw[len - 1] << 8))) {
        return Py_None;
    }
    gp_message_t m;
    gp_decode_payload(d->msg_id, raw + GP_HEADER_SIZE, d->size, &m);
    PyObject *items[GP_MAX_MSG_SIZE];
    for (Py_ssize_t i = 0; i < d->field_count; i++) {
        items[i] = get_field(&d->fields[i], (const char *)&m);
        if (items[i] == NULL) {
            for (Py_ssize_t j = 0; j < i; j++) {
                Py_DECREF(items[j]);
            }
            return NULL;
        }
    }
    PyObject *msg = new_tuple_of(e->cls, items, d->field_count);
    if (msg == NULL) {
        return NULL;
    }
    PyObject *fitems[4] = {msg, PyLong_FromLong(raw[2]), PyLong_FromLong(raw[3]), part};
    Py_INCREF(part);
    return new_tuple_of(frame_cls, fitems, 4);
}

/* feed_split(data, skip_first, last_seq, slow) -> (out, tail, frames, gaps, repeats, last)
 *
 * data holds at least one delimiter. Every run before the last delimiter is decoded in
 * order (the first skipped if skip_first: the end of an oversized run already reported);
 * empty runs are idle line. A run the fast path does not take goes to slow(part), which
 * returns a Frame or a FrameError (and counts the error). last_seq is -1 for none. */
static PyObject *mod_feed_split(PyObject *module, PyObject *const *args, Py_ssize_t nargs)
{
    (void)module;
    if (nargs != 4 || !PyBytes_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "feed_split(data: bytes, skip_first, last_seq, slow)");
        return NULL;
    }
    PyObject *data = args[0];
    int skip_first = PyObject_IsTrue(args[1]);
    long last = PyLong_AsLong(args[2]);
    if (skip_first < 0 || (last == -1 && PyErr_Occurred())) {
        return NULL;
    }
    PyObject *slow = args[3];
    const uint8_t *buf = (const uint8_t *)PyBytes_AS_STRING(data);
    Py_ssize_t size = PyBytes_GET_SIZE(data);
    PyObject *out = PyList_New(0);
    if (out == NULL) {
        return NULL;
    }
    long frames = 0, gaps = 0, repeats = 0;
    Py_ssize_t start = 0;
    for (;;) {
        const uint8_t *z = memchr(buf + start, 0, (size_t)(size - start));
        if (z == NULL) {
            break;
        }
        Py_ssize_t end = z - buf;
        Py_ssize_t n = end - start;
        Py_ssize_t at = start;
        start = end + 1;
        if (skip_first) {
            skip_first = 0;
            continue;
        }
        if (n == 0) {
            continue;
        }
        PyObject *part = PyBytes_FromStringAndSize((const char *)buf + at, n);
        if (part == NULL) {
            goto fail;
        }
        PyObject *item = decode_fast(buf + at, n, part);
        if (item == Py_None) {
            item = PyObject_CallOneArg(slow, part);
        }
        Py_DECREF(part);
        if (item == NULL) {
            goto fail;
        }
        long seq = -1;
        if (Py_TYPE(item) == frame_cls) {
            seq = PyLong_AsLong(PyTuple_GET_ITEM(item, 1));
            if (seq == -1 && PyErr_Occurred()) {
                Py_DECREF(item);
                goto fail;
            }
            frames++;
        } else if (Py_TYPE(item) == unknown_cls) {
            /* A CRC-valid frame of an id this table lacks: where the Python decoder gives
             * the error the frame's sequence number (seq), it counts as seen, not lost. */
            PyObject *s = PyObject_GetAttrString(item, "seq");
            if (s == NULL) {
                PyErr_Clear();
            } else {
                seq = PyLong_Check(s) ? PyLong_AsLong(s) : -1;
                Py_DECREF(s);
                if (seq == -1 && PyErr_Occurred()) {
                    Py_DECREF(item);
                    goto fail;
                }
            }
        }
        if (seq >= 0) {
            if (last >= 0) {
                long step = (seq - last) & 0xFF;
                if (step == 0) {
                    repeats++;
                } else if (step != 1) {
                    gaps += step - 1;
                }
            }
            last = seq;
        }
        int rc = PyList_Append(out, item);
        Py_DECREF(item);
        if (rc < 0) {
            goto fail;
        }
    }
    PyObject *tail = PyBytes_FromStringAndSize((const char *)buf + start, size - start);
    if (tail == NULL) {
        goto fail;
    }
    return Py_BuildValue("(NNllll)", out, tail, frames, gaps, repeats, last);
fail:
    Py_DECREF(out);
    return NULL;
}

/* ---- set-up ---------------------------------------------------------------------------- */

/* register(cls, msg_id, field_names, size): bind a message class to the C table, checking
 * that both sides were generated from the same message table. */
static PyObject *mod_register(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *cls, *names;
    int msg_id, size;
    if (!PyArg_ParseTuple(args, "O!iO!i:register", &PyType_Type, &cls, &msg_id, &PyTuple_Type,
                          &names, &size)) {
        return NULL;
    }
    const gp_msg_desc_t *d = msg_id >= 0 && msg_id < 256 ? gp_msg_desc((uint8_t)msg_id) : NULL;
    if (d == NULL || d->size != size || d->field_count != PyTuple_GET_SIZE(names) ||
        !PyType_IsSubtype((PyTypeObject *)cls, &PyTuple_Type)) {
        PyErr_Format(PyExc_ValueError, "_cframe: message 0x%02X does not match the C table",
                     msg_id);
        return NULL;
    }
    int numeric = 1;
    for (Py_ssize_t i = 0; i < d->field_count; i++) {
        PyObject *name = PyTuple_GET_ITEM(names, i);
        if (!PyUnicode_Check(name) ||
            PyUnicode_CompareWithASCIIString(name, d->fields[i].name) != 0) {
            PyErr_Format(PyExc_ValueError, "_cframe: message 0x%02X field %zd is not %s",
                         msg_id, i, d->fields[i].name);
            return NULL;
        }
        if (d->fields[i].kind == GP_FIELD_TEXT) {
            numeric = 0;
        }
    }
    Py_INCREF(cls);
    Py_XDECREF(by_id[msg_id].cls);
    by_id[msg_id].cls = (PyTypeObject *)cls;
    by_id[msg_id].desc = d;
    by_id[msg_id].numeric = numeric;
    Py_RETURN_NONE;
}

/* bind(frame_cls, encode_general, unknown_cls): the Frame class, the Python fallback
 * encoder and the error class of CRC-valid frames of unknown ids. */
static PyObject *mod_bind(PyObject *module, PyObject *args)
{
    (void)module;
    PyObject *fc, *general, *uc;
    if (!PyArg_ParseTuple(args, "O!OO!:bind", &PyType_Type, &fc, &general, &PyType_Type, &uc)) {
        return NULL;
    }
    Py_INCREF(uc);
    Py_XSETREF(unknown_cls, (PyTypeObject *)uc);
    Py_INCREF(fc);
    Py_XSETREF(frame_cls, (PyTypeObject *)fc);
    Py_INCREF(general);
    Py_XSETREF(encode_general, general);
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"register", mod_register, METH_VARARGS, "register(cls, msg_id, field_names, size)"},
    {"bind", mod_bind, METH_VARARGS, "bind(frame_cls, encode_general, unknown_cls)"},
    {"encode", (PyCFunction)(void (*)(void))mod_encode, METH_FASTCALL,
     "encode(msg, seq, flags) -> bytes, or None where the Python path must do it"},
    {"feed_split", (PyCFunction)(void (*)(void))mod_feed_split, METH_FASTCALL,
     "feed_split(data, skip_first, last_seq, slow) -> (out, tail, frames, gaps, repeats, last)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module_def = {
    PyModuleDef_HEAD_INIT, "protocol._cframe",
    "The frame hot paths in C: the firmware's C protocol library behind protocol.framing.", -1,
    module_methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__cframe(void);

PyMODINIT_FUNC PyInit__cframe(void)
{
    if (PyType_Ready(&EncoderType) < 0) {
        return NULL;
    }
    PyObject *m = PyModule_Create(&module_def);
    if (m == NULL) {
        return NULL;
    }
    Py_INCREF(&EncoderType);
    if (PyModule_AddObject(m, "Encoder", (PyObject *)&EncoderType) < 0) {
        Py_DECREF(&EncoderType);
        Py_DECREF(m);
        return NULL;
    }
    /* protocol.framing checks API: a module built from older glue is not used */
    if (PyModule_AddIntConstant(m, "API", 2) < 0 ||
        PyModule_AddIntConstant(m, "MAX_WIRE", GP_MAX_WIRE) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
