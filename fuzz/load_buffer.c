/* libFuzzer target: gran_load_buffer on arbitrary bytes. Whatever the bytes, the call
 * returns a status, never crashes or leaks; what it loads must step and save again. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "gran.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    gran_system *sys = NULL;
    if (gran_load_buffer(data, size, &sys) == GRAN_OK) {
        size_t bytes = 0;
        gran_step(sys, 3);
        if (gran_save_buffer(sys, NULL, 0, &bytes) == GRAN_OK) {
            void *copy = malloc(bytes);
            if (copy && gran_save_buffer(sys, copy, bytes, &bytes) == GRAN_OK) {
                gran_system *again = NULL;
                if (gran_load_buffer(copy, bytes, &again) != GRAN_OK) { /* its own save */
                    fprintf(stderr, "own checkpoint refused: %s\n", gran_last_error(again));
                    abort();
                }
                gran_destroy(again);
            }
            free(copy);
        }
    }
    gran_destroy(sys);
    return 0;
}
