/**
 * @file sbms_file.h
 * @brief Host-only helper: read a whole file into memory.
 */
#ifndef SBMS_FILE_H
#define SBMS_FILE_H

#include <stddef.h>

/**
 * Reads the whole file at path into a NUL-terminated buffer from malloc (the caller frees
 * it); *len (if not NULL) gets the byte count, which excludes the terminator (the content
 * may itself hold NUL bytes).
 * @return the buffer; NULL with errno set if the file cannot be opened or read, or memory
 *         runs out (ENOMEM).
 */
char *sbms_file_read(const char *path, size_t *len);

#endif /* SBMS_FILE_H */
