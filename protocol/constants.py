"""Protocol-wide constants (see SPEC.md §Frame)."""

PROTOCOL_MAJOR = 1
PROTOCOL_MINOR = 1  # 1.1: ACK.time_ms (SPEC §5 lists what each minor added)

HEADER_SIZE = 5  # version, msg_id, seq, flags, length
CRC_SIZE = 2
MAX_PAYLOAD = 247  # keeps header + payload + CRC <= 254 bytes: COBS then adds exactly one byte
MAX_RAW = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE  # 254
MAX_ENCODED = MAX_RAW + 1  # 255: the longest run of bytes between two delimiters
MAX_WIRE = MAX_ENCODED + 1  # 256 with the delimiter
MIN_RAW = HEADER_SIZE + CRC_SIZE  # 7: a frame with an empty payload
CRC_INIT = 0xFFFF
