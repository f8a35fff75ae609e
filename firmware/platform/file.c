/**
 * @file file.c
 * @brief Whole-file reading for the host programs and tests (see sbms_file.h).
 */
#define _POSIX_C_SOURCE 200809L
#include "sbms_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Closes fd keeping errno err; returns NULL after freeing buf. */
static char *fail_close(int fd, char *buf, int err)
{
    free(buf);
    (void)close(fd);
    errno = err;
    return NULL;
}

char *sbms_file_read(const char *path, size_t *len)
{
    struct stat sb;
    char *buf;
    size_t n = 0;
    int fd;

    if (path == NULL) {
        errno = EINVAL;
        return NULL;
    }
    /* O_NONBLOCK: opening a FIFO without a writer would block in open() itself */
    fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        return NULL;
    }
    if (fstat(fd, &sb) != 0) {
        return fail_close(fd, NULL, errno);
    }
    if (S_ISDIR(sb.st_mode)) {
        return fail_close(fd, NULL, EISDIR);
    }
    if (!S_ISREG(sb.st_mode)) {
        return fail_close(fd, NULL, ENODEV);
    }
    if (sb.st_size < 0 || (unsigned long long)sb.st_size > SBMS_FILE_MAX_BYTES) {
        return fail_close(fd, NULL, EFBIG);
    }
    /* the size may change while we read: read up to the limit plus one byte to tell */
    buf = malloc(SBMS_FILE_MAX_BYTES + 2);
    if (buf == NULL) {
        return fail_close(fd, NULL, ENOMEM);
    }
    for (;;) {
        ssize_t got = read(fd, buf + n, SBMS_FILE_MAX_BYTES + 1 - n);
        if (got < 0) {
            if (errno == EINTR) {
                continue;
            }
            return fail_close(fd, buf, errno);
        }
        if (got == 0) {
            break;
        }
        n += (size_t)got;
        if (n > SBMS_FILE_MAX_BYTES) {
            return fail_close(fd, buf, EFBIG);
        }
    }
    if (close(fd) != 0) {
        int err = errno;
        free(buf);
        errno = err;
        return NULL;
    }
    buf[n] = '\0';
    if (len != NULL) {
        *len = n;
    }
    return buf;
}

const char *sbms_file_strerror(int errnum)
{
    switch (errnum) {
    case ENODEV:
        return "not a regular file";
    case EFBIG:
        return "larger than 1048576 bytes";
    case ENOMEM:
        return "out of memory";
    default:
        return strerror(errnum);
    }
}
