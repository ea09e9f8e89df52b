/* libFuzzer target: scene JSON (sim/scene.h). A scene read from JSON is prepared (its
 * geometry checked); an accepted and prepared scene must write as JSON and read back
 * to a scene that writes the same JSON. */
#include "fuzzkit.h"
#include "sim/scene.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = fk_text(data, size);
    static sim_scene sc, back;
    sim_scene_default(&sc);
    char err[512] = "";
    if (memchr(data, 0, size) == NULL && sim_scene_from_json(&sc, text, err, sizeof err) == 0 &&
        sim_scene_prepare(&sc, err, sizeof err) == 0) {
        char *js = sim_scene_to_json(&sc);
        fk_check(js != NULL, "an accepted scene does not write");
        sim_scene_default(&back);
        fk_check(sim_scene_from_json(&back, js, err, sizeof err) == 0, "written scene refused: %s", err);
        fk_check(sim_scene_prepare(&back, err, sizeof err) == 0, "written scene not prepared: %s", err);
        char *js2 = sim_scene_to_json(&back);
        fk_check(js2 != NULL && strcmp(js, js2) == 0, "scene JSON round trip differs");
        free(js);
        free(js2);
    } else {
        fk_check(err[0] != '\0' || memchr(data, 0, size) != NULL, "a refusal without a reason");
        fk_check(strchr(err, '\n') == NULL, "a reason of more than one line: \"%s\"", err);
    }
    free(text);
    return 0;
}
