/*
 * FHIR R4 export (fw/fhir.h).
 */
#include "fw/fhir.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define UCUM "http://unitsofmeasure.org"
#define LOINC "http://loinc.org"

double fw_fhir_round(double v)
{
    return round(v * 1000.0) / 1000.0;
}

/* a name-based UUID (FNV-1a of "kind/a/b", two rounds), version and variant bits set */
static void uuid(const char *kind, const char *a, const char *b, char out[46])
{
    uint64_t h[2] = {14695981039346656037ull, 0x9e3779b97f4a7c15ull};
    for (int r = 0; r < 2; r++) {
        const char *parts[3] = {kind, a, b != NULL ? b : ""};
        for (int p = 0; p < 3; p++) {
            for (const char *s = parts[p]; *s; s++) {
                h[r] ^= (unsigned char)*s;
                h[r] *= 1099511628211ull;
            }
            h[r] ^= '/';
            h[r] *= 1099511628211ull;
        }
    }
    h[0] = (h[0] & ~0xf000ull) | 0x5000ull;
    h[1] = (h[1] & 0x3fffffffffffffffull) | 0x8000000000000000ull;
    snprintf(out, 46, "urn:uuid:%08x-%04x-%04x-%04x-%012llx", (unsigned)(h[0] >> 32),
             (unsigned)((h[0] >> 16) & 0xffff), (unsigned)(h[0] & 0xffff), (unsigned)(h[1] >> 48),
             (unsigned long long)(h[1] & 0xffffffffffffull));
}

static cJSON *entry(cJSON *entries, const char *url, const char *type)
{
    cJSON *e = cJSON_CreateObject();
    cJSON_AddStringToObject(e, "fullUrl", url);
    cJSON *r = cJSON_AddObjectToObject(e, "resource");
    cJSON_AddStringToObject(r, "resourceType", type);
    cJSON_AddStringToObject(r, "id", url + 9); /* the UUID: a valid resource id */
    cJSON_AddItemToArray(entries, e);
    return r;
}

static void coding(cJSON *concept, const char *system, const char *code, const char *display)
{
    cJSON *arr = cJSON_GetObjectItem(concept, "coding");
    if (arr == NULL) {
        arr = cJSON_AddArrayToObject(concept, "coding");
    }
    cJSON *c = cJSON_CreateObject();
    cJSON_AddStringToObject(c, "system", system);
    cJSON_AddStringToObject(c, "code", code);
    if (display != NULL) {
        cJSON_AddStringToObject(c, "display", display);
    }
    cJSON_AddItemToArray(arr, c);
}

static void ref(cJSON *o, const char *key, const char *url)
{
    cJSON_AddStringToObject(cJSON_AddObjectToObject(o, key), "reference", url);
}

static void component(cJSON *comps, const char *system, const char *code, const char *display,
                      double value, const char *unit)
{
    if (!isfinite(value)) {
        return;
    }
    cJSON *c = cJSON_CreateObject();
    coding(cJSON_AddObjectToObject(c, "code"), system, code, display);
    cJSON *q = cJSON_AddObjectToObject(c, "valueQuantity");
    cJSON_AddNumberToObject(q, "value", fw_fhir_round(value));
    cJSON_AddStringToObject(q, "unit", unit);
    cJSON_AddStringToObject(q, "system", UCUM);
    cJSON_AddStringToObject(q, "code", unit);
    cJSON_AddItemToArray(comps, c);
}

static const char *aetiology_text(int a)
{
    static const char *const t[] = {"Venous leg ulcer", "Diabetic foot ulcer", "Pressure ulcer",
                                    "Arterial ulcer", "Surgical wound", "Wound"};
    return a >= 0 && a < 6 ? t[a] : "Wound";
}

cJSON *fw_fhir_bundle(const char *patient, const fw_history *h, int n, const char *timestamp)
{
    cJSON *b = cJSON_CreateObject();
    if (b == NULL) {
        return NULL;
    }
    cJSON_AddStringToObject(b, "resourceType", "Bundle");
    cJSON_AddStringToObject(b, "type", "collection");
    if (timestamp != NULL) {
        cJSON_AddStringToObject(b, "timestamp", timestamp);
    }
    cJSON *entries = cJSON_AddArrayToObject(b, "entry");
    char purl[46];
    uuid("Patient", patient, NULL, purl);
    cJSON *p = entry(entries, purl, "Patient");
    cJSON *ids = cJSON_AddArrayToObject(p, "identifier");
    cJSON *id = cJSON_CreateObject();
    cJSON_AddStringToObject(id, "system", "urn:woundscan:device-patient-id");
    cJSON_AddStringToObject(id, "value", patient);
    cJSON_AddItemToArray(ids, id);
    /* the devices: one per calibration id */
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < h[i].n; j++) {
            if (h[i].visits[j].from_template) {
                continue; /* measured by hand: no scanner took part */
            }
            const char *cal = h[i].visits[j].calibration_id[0] ? h[i].visits[j].calibration_id : "unknown";
            char durl[46];
            uuid("Device", cal, NULL, durl);
            bool seen = false;
            for (cJSON *e = entries->child; e != NULL && !seen; e = e->next) {
                seen = strcmp(cJSON_GetObjectItem(e, "fullUrl")->valuestring, durl) == 0;
            }
            if (seen) {
                continue;
            }
            cJSON *d = entry(entries, durl, "Device");
            cJSON *names = cJSON_AddArrayToObject(d, "deviceName");
            cJSON *nm = cJSON_CreateObject();
            cJSON_AddStringToObject(nm, "name", "WoundScan");
            cJSON_AddStringToObject(nm, "type", "manufacturer-name");
            cJSON_AddItemToArray(names, nm);
            cJSON_AddStringToObject(cJSON_AddObjectToObject(d, "type"), "text",
                                    "structured-light wound scanner");
            cJSON *props = cJSON_AddArrayToObject(d, "property");
            cJSON *pr = cJSON_CreateObject();
            cJSON_AddStringToObject(cJSON_AddObjectToObject(pr, "type"), "text", "calibration");
            cJSON *vc = cJSON_AddArrayToObject(pr, "valueCode");
            cJSON *cc = cJSON_CreateObject();
            cJSON_AddStringToObject(cc, "text", cal);
            cJSON_AddItemToArray(vc, cc);
            cJSON_AddItemToArray(props, pr);
        }
    }
    for (int i = 0; i < n; i++) {
        const fw_wound *w = &h[i].wound;
        char curl[46];
        uuid("Condition", patient, w->wound, curl);
        cJSON *c = entry(entries, curl, "Condition");
        cJSON *cids = cJSON_AddArrayToObject(c, "identifier");
        cJSON *cid = cJSON_CreateObject();
        cJSON_AddStringToObject(cid, "system", "urn:woundscan:wound-id");
        cJSON_AddStringToObject(cid, "value", w->wound);
        cJSON_AddItemToArray(cids, cid);
        coding(cJSON_AddObjectToObject(c, "clinicalStatus"),
               "http://terminology.hl7.org/CodeSystem/condition-clinical", "active", NULL);
        cJSON *code = cJSON_AddObjectToObject(c, "code");
        cJSON_AddStringToObject(code, "text", aetiology_text(w->aetiology));
        cJSON *sites = cJSON_AddArrayToObject(c, "bodySite");
        cJSON *site = cJSON_CreateObject();
        if (w->site_snomed[0]) {
            coding(site, "http://snomed.info/sct", w->site_snomed, NULL);
        }
        cJSON_AddStringToObject(site, "text", w->site[0] ? w->site : "not recorded");
        cJSON_AddItemToArray(sites, site);
        ref(c, "subject", purl);
        if (w->first_seen[0]) {
            cJSON_AddStringToObject(c, "onsetDateTime", w->first_seen);
        }
        for (int j = 0; j < h[i].n; j++) {
            const fw_visit *v = &h[i].visits[j];
            char ourl[46], vid[32], durl[46];
            snprintf(vid, sizeof vid, "%lld", (long long)v->id);
            uuid("Observation", patient, vid, ourl);
            uuid("Device", v->calibration_id[0] ? v->calibration_id : "unknown", NULL, durl);
            cJSON *o = entry(entries, ourl, "Observation");
            cJSON *prof = cJSON_AddArrayToObject(cJSON_AddObjectToObject(o, "meta"), "profile");
            cJSON_AddItemToArray(prof, cJSON_CreateString(FW_FHIR_WOUND_SIZE_PROFILE));
            cJSON_AddStringToObject(o, "status", "final");
            cJSON *cat = cJSON_CreateObject();
            coding(cat, "http://terminology.hl7.org/CodeSystem/observation-category", "exam", "Exam");
            cJSON_AddItemToArray(cJSON_AddArrayToObject(o, "category"), cat);
            coding(cJSON_AddObjectToObject(o, "code"), LOINC, "72287-6", "Wound size panel");
            ref(o, "subject", purl);
            cJSON *focus = cJSON_AddArrayToObject(o, "focus");
            cJSON *fr = cJSON_CreateObject();
            cJSON_AddStringToObject(fr, "reference", curl);
            cJSON_AddItemToArray(focus, fr);
            cJSON_AddStringToObject(o, "effectiveDateTime", v->taken_at);
            if (v->from_template) {
                cJSON_AddStringToObject(cJSON_AddObjectToObject(o, "method"), "text",
                                        "measured by hand; area and volume from a PDE wound template "
                                        "(not scanned)");
            } else {
                ref(o, "device", durl);
            }
            cJSON *comps = cJSON_AddArrayToObject(o, "component");
            component(comps, LOINC, "39126-8", "Length of Wound", v->length_mm / 10.0, "cm");
            component(comps, LOINC, "39125-0", "Width of Wound", v->width_mm / 10.0, "cm");
            component(comps, LOINC, "39127-6", "Depth of Wound", v->max_depth_mm / 10.0, "cm");
            component(comps, LOINC, "89260-4", "Area of wound", v->area_mm2 / 100.0, "cm2");
            component(comps, FW_FHIR_WOUND_OBSERVATION_TYPE, "woundvolume", "Volume of Wound",
                      v->volume_mm3 / 1000.0, "mL");
        }
    }
    return b;
}
