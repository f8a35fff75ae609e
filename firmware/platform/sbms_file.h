/**
 * @file sbms_file.h
 * @brief Host-only helper: read a whole (small, regular) file into memory.
 *
 * Platform layer (firmware/platform/README.md): POSIX open/fstat/read, once at start-up
 * (the model file, a key). Cost: O(file size), one allocation of it. Errors: NULL and errno
 * (below), never a partial text.
 */
#ifndef SBMS_FILE_H
#define SBMS_FILE_H

#include <stddef.h>

/** The largest file sbms_file_read() reads (bytes): 1 MiB, 50x the largest model here. */
#define SBMS_FILE_MAX_BYTES (1024u * 1024u)

/**
 * Reads the whole regular file at path into a NUL-terminated buffer from malloc (the
 * caller frees it); *len (if not NULL) gets the byte count, which excludes the terminator
 * (the content may itself hold NUL bytes).
 *
 * Bounded: the file is opened with O_NONBLOCK (a FIFO without a writer does not block),
 * must be a regular file (fstat, S_ISREG: not a FIFO, a device such as /dev/zero, a
 * socket or a directory), and at most SBMS_FILE_MAX_BYTES are read: a longer file is an
 * error, not a truncated text.
 *
 * @return the buffer; NULL with errno set if the file cannot be opened or read (the
 *         system's errno), is not a regular file (ENODEV; EISDIR for a directory), is
 *         longer than SBMS_FILE_MAX_BYTES (EFBIG), or memory runs out (ENOMEM). Describe
 *         errno with sbms_file_strerror().
 */
char *sbms_file_read(const char *path, size_t *len);

/**
 * The reason for errno errnum after sbms_file_read() failed: "not a regular file" for
 * ENODEV, "larger than 1048576 bytes" for EFBIG, "out of memory" for ENOMEM, else
 * strerror(errnum). Returns a static string.
 */
const char *sbms_file_strerror(int errnum);

#endif /* SBMS_FILE_H */
