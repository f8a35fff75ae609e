/**
 * @file lcm_url.c
 * @brief Which LCM URLs stay on this host (see sbms_lcm_url.h).
 */
#include "sbms_lcm_url.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* the value of the ttl option of a udpm URL's query ("...?a=b&ttl=N"), or NULL */
static const char *ttl_value(const char *url)
{
    const char *q = strchr(url, '?');
    while (q != NULL) {
        ++q;
        if (strncmp(q, "ttl=", 4) == 0) {
            return q + 4;
        }
        q = strchr(q, '&');
    }
    return NULL;
}

int sbms_lcm_url_check(const char *url, int allow_network, char *err, size_t errlen)
{
    const char *u = url;
    if (allow_network) {
        return 0;
    }
    if (u == NULL || u[0] == '\0') {
        u = getenv("LCM_DEFAULT_URL");
        if (u == NULL || u[0] == '\0') {
            return 0;                      /* LCM's own default: udpm with ttl 0 */
        }
    }
    if (strncmp(u, "memq://", 7) == 0 || strncmp(u, "file://", 7) == 0) {
        return 0;
    }
    if (strncmp(u, "udpm://", 7) == 0) {
        const char *ttl = ttl_value(u);
        char *end = NULL;
        long v = 0;
        if (ttl == NULL) {
            return 0;
        }
        v = strtol(ttl, &end, 10);
        if (end != ttl && (*end == '\0' || *end == '&') && v == 0) {
            return 0;
        }
        snprintf(err, errlen, "LCM URL '%s' has ttl other than 0: it reaches beyond this host (LCM has no"
                              " authentication); give --allow-network to mean it", u);
        return -1;
    }
    snprintf(err, errlen, "LCM URL '%s' is not memq://, file:// or udpm:// with ttl=0: it may reach beyond this"
                          " host; give --allow-network to mean it", u);
    return -1;
}
