/* Built by .ci/run with `pkg-config --cflags --libs fj` against the
 * installed package (fjc/CMakeLists.txt): the header and the library are
 * found, link, and agree on the version; one model found by name.
 * Prints "pkg_config_check: ok fj <version>" and exits 0, else exits 1. */
#include <fj.h>

#include <stdio.h>
#include <string.h>

int main(void) {
    char header[64];
    snprintf(header, sizeof header, "%u.%u.%u", (unsigned)FJ_VERSION_MAJOR, (unsigned)FJ_VERSION_MINOR,
             (unsigned)FJ_VERSION_PATCH);
    if (fj_version_major() != FJ_VERSION_MAJOR || fj_version_minor() != FJ_VERSION_MINOR ||
        fj_version_patch() != FJ_VERSION_PATCH || strncmp(fj_version(), header, strlen(header)) != 0) {
        printf("pkg_config_check: FAILED header fj.h is %s, library says %s\n", header, fj_version());
        return 1;
    }
    const FjModel *model = NULL;
    if (fj_model_find("two_link", &model) != FJ_STATUS_OK || fj_model_joints(model) != 2) {
        printf("pkg_config_check: FAILED two_link: %s\n", fj_last_error());
        return 1;
    }
    printf("pkg_config_check: ok fj %s\n", fj_version());
    return 0;
}
