/*
 * A patient's record as a FHIR R4 Bundle (type "collection", JSON through cJSON), for
 * the clinic's EHR (docs/records.md, "FHIR export"):
 *   - the Patient, carrying the pseudonymous device-local id only;
 *   - a Condition per wound, with its body site (text, and the SNOMED CT code when
 *     recorded) and aetiology;
 *   - a Device per calibration the visits used, naming WoundScan and the calibration id;
 *   - per visit an Observation of the HL7 lower-extremity skin and wound assessment
 *     IG's WoundSize profile: LOINC 72287-6 (wound size panel) with components 39126-8
 *     length, 39125-0 width, 39127-6 depth (cm), 89260-4 area (cm2) and the IG's local
 *     code woundvolume (mL), all in UCUM (http://unitsofmeasure.org). Values are the
 *     history's, rounded to 0.001 of the unit.
 * References between entries are urn:uuid full URLs derived from the ids, so the same
 * store exports the same Bundle (but for its timestamp).
 */
#ifndef WOUNDSCAN_FW_FHIR_H
#define WOUNDSCAN_FW_FHIR_H

#include <cjson/cJSON.h>

#include "fw/history.h"

#define FW_FHIR_WOUND_SIZE_PROFILE \
    "http://hl7.org/fhir/us/lower-extremity-skin-wound-assessment/StructureDefinition/WoundSize"
#define FW_FHIR_WOUND_OBSERVATION_TYPE \
    "http://hl7.org/fhir/us/lower-extremity-skin-wound-assessment/wound-observation-type"

/* The Bundle of a patient's wounds h[0..n) (a new cJSON; the caller deletes it), or
 * NULL when out of memory. timestamp: an instant ("2026-01-05T10:00:00Z") or NULL. */
cJSON *fw_fhir_bundle(const char *patient, const fw_history *h, int n, const char *timestamp);

/* value rounded as the Bundle writes it */
double fw_fhir_round(double v);

#endif
