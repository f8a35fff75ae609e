/**
 * @file sbms_lcm_url.h
 * @brief Host-only: which LCM URLs a node may use without being told it may reach the
 *        network.
 *
 * LCM carries no authentication, and a UDP multicast URL with ttl > 0 sends every message
 * (and accepts every message) beyond this host. The nodes therefore take, unless
 * --allow-network is given: memq:// (in-process), file:// (a log), and udpm:// with ttl 0
 * (LCM's default when the URL does not say). No URL means LCM_DEFAULT_URL from the
 * environment, or LCM's default (udpm, ttl 0), and is checked the same way.
 *
 * Platform layer (firmware/platform/README.md): string checks only (libc; LCM itself is not
 * called), once at a node's start-up. Cost: O(length of the URL), no allocation. Errors: -1
 * and the reason in err.
 */
#ifndef SBMS_LCM_URL_H
#define SBMS_LCM_URL_H

#include <stddef.h>

/**
 * @param url            the --lcm-url value, or NULL for LCM's default (LCM_DEFAULT_URL)
 * @param allow_network  1: anything goes
 * @param err, errlen    the reason on refusal ("udpm://...?ttl=1 reaches beyond this host")
 * @return 0 if the URL may be used; -1 with err set if not.
 */
int sbms_lcm_url_check(const char *url, int allow_network, char *err, size_t errlen);

#endif /* SBMS_LCM_URL_H */
