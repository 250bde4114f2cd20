/* endless-fw-events --markdown: the event table of docs/telemetry.md, printed from the
 * protocol library's table (endless_fw_event_templates); docs.event-table checks that the
 * docs hold exactly this. */
#include <stdio.h>
#include <string.h>

#include "endless/protocol/events.h"

int main(int argc, char **argv)
{
    if (argc != 2 || strcmp(argv[1], "--markdown") != 0) {
        fprintf(stderr, "usage: endless-fw-events --markdown\n");
        return 2;
    }
    static const char *sev[] = {"info", "warning", "fault"};
    size_t n = 0;
    const endless_fw_event_template_t *t = endless_fw_event_templates(&n);
    printf("| code | name | severity | detail | text |\n|---|---|---|---|---|\n");
    for (size_t k = 0; k < n; k++) {
        const endless_fw_event_code_t c = (endless_fw_event_code_t)t[k].code;
        printf("| %d | %s | %s | %u | `%s` |\n", t[k].code, endless_fw_event_str(c),
               sev[endless_fw_event_severity(c)], (unsigned)t[k].detail, t[k].text);
    }
    return 0;
}
