/**
 * @file sbms_cli.h
 * @brief Host-only helpers for the command-line programs: strict number parsing.
 */
#ifndef SBMS_CLI_H
#define SBMS_CLI_H

/**
 * Parses a whole string as one finite number.
 * @return 0 and *out set; -1 if s is empty, has trailing characters, overflows or is not
 *         finite (then *out is unspecified).
 */
int sbms_cli_parse_double(const char *s, double *out);

/**
 * Parses a comma-separated list of 1..max finite numbers ("0.3,0.2,0.1").
 * @return 0 with out[0..*count) set; -1 for an empty list, an empty element, more than max
 *         numbers or any element sbms_cli_parse_double would reject.
 */
int sbms_cli_parse_list(const char *s, double *out, int max, int *count);

#endif /* SBMS_CLI_H */
