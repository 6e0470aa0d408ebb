/* Positive spec tests: every .json file in api/examples parses and validates (the folder is globbed, so
 * examples other engineers add are covered), and the parser's promises hold: 1e3 is a number, integers stand
 * for reals, defaults are filled, the text is kept, several errors are reported at once with suggestions. */
#include <dirent.h>
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "meniscus_api/spec.h"

/* check.h's REQUIRE returns 1 from main; these helpers are void */
#define REQUIRE_VOID(cond)                                                                                   \
  do {                                                                                                       \
    int ok_ = (cond);                                                                                        \
    CHECK(ok_, "%s", "required");                                                                            \
    if (!ok_) return;                                                                                        \
  } while (0)

static msc_spec_errors errs; /* 32 KB: kept off the stack */

static int parse(const char *text, msc_scene *s) {
  int rc = msc_spec_parse(text, strlen(text), s, &errs);
  if (rc != 0) {
    char buf[4096];
    msc_spec_errors_format(&errs, buf, sizeof buf);
    fprintf(stderr, "refused:\n%s", buf);
  }
  return rc;
}

static void test_examples(const char *dir_path) {
  DIR *dir = opendir(dir_path);
  CHECK(dir != NULL, "cannot open %s", dir_path);
  if (!dir) return;
  int n = 0;
  struct dirent *de;
  while ((de = readdir(dir))) {
    size_t len = strlen(de->d_name);
    if (len < 6 || strcmp(de->d_name + len - 5, ".json") != 0) continue;
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir_path, de->d_name);
    msc_scene s;
    int rc = msc_spec_load_file(path, &s, &errs);
    char buf[4096];
    msc_spec_errors_format(&errs, buf, sizeof buf);
    CHECK(rc == 0, "example %s refused:\n%s", de->d_name, buf);
    if (rc == 0) {
      CHECK(s.spec_json != NULL && strlen(s.spec_json) > 0, "%s: spec text not kept", de->d_name);
      CHECK(s.n_stages >= 1, "%s: no stages", de->d_name);
      /* a deep copy validates the same and frees independently */
      msc_scene copy;
      msc_error e;
      CHECK(msc_scene_copy(&copy, &s, &e) == 0, "%s: copy failed: %s", de->d_name, e.message);
      CHECK(msc_scene_validate(&copy, &e) == 0, "%s: copy does not validate: %s: %s", de->d_name, e.path,
            e.message);
      msc_scene_free(&s);
      CHECK(copy.spec_json && strlen(copy.spec_json) > 0, "%s: copy lost the spec text", de->d_name);
      msc_scene_free(&copy);
      printf("example %-30s ok\n", de->d_name);
    }
    n++;
  }
  closedir(dir);
  CHECK(n >= 2, "expected at least demo.json and doublet.json in %s, found %d", dir_path, n);
}

static const char *const minimal = "{\"scene\": {\"domain\": {\"size\": [1e-3, 1e-3, 1e-3]},"
                                   " \"grains\": [{\"center\": [5e-4, 5e-4, 5e-4], \"radius\": 1e-4}]}}";

static void test_defaults(void) {
  msc_scene s;
  REQUIRE_VOID(parse(minimal, &s) == 0);
  CHECK(strcmp(s.name, "unnamed") == 0, "name %s", s.name);
  CHECK(s.n_fluids == 0, "a scene without fluids is dry (n_fluids %d)", s.n_fluids);
  CHECK(s.n_stages == 1 && s.stages[0].kind == MSC_STAGE_EQUILIBRATE, "default protocol: one equilibrate");
  CHECK(strcmp(s.stages[0].name, "equilibrate") == 0, "stage name %s", s.stages[0].name);
  CHECK(isnan(s.stages[0].tolerance) && s.stages[0].max_steps == 0, "stage limits default to numerics");
  CHECK(s.contact_angle_deg == 90.0, "contact angle %g", s.contact_angle_deg);
  CHECK(!s.grains[0].fixed, "fixed defaults to false");
  CHECK(isnan(s.grains[0].contact_angle_deg), "grain angle defaults to the scene's");
  CHECK(msc_scene_grain_contact_angle(&s, 0) == 90.0, "resolved grain angle");
  CHECK(s.grains[0].material.density == 2650.0, "default material density %g", s.grains[0].material.density);
  CHECK(s.numerics.lattice == MSC_LATTICE_D3Q19 && s.numerics.phase_lattice == MSC_LATTICE_D3Q7, "lattices");
  CHECK(s.numerics.collision == MSC_COLLISION_MRT, "collision");
  CHECK(!s.numerics.link_force, "interface_force defaults to standard");
  CHECK(s.numerics.interface_width_cells == 5.0, "W %g", s.numerics.interface_width_cells);
  CHECK(s.numerics.equilibrium_tolerance == 1e-4, "tolerance");
  CHECK(s.numerics.max_steps_per_stage == 20000, "max steps %ld", s.numerics.max_steps_per_stage);
  CHECK(isnan(s.numerics.dx) && s.numerics.cells_per_radius == 8.0, "resolution defaults");
  CHECK(isnan(s.numerics.density_ratio_lattice), "density ratio defaults to SI");
  CHECK(s.record.every_steps == 200, "every_steps %ld", s.record.every_steps);
  CHECK(s.record.grains && s.record.stress && !s.record.clusters, "record defaults follow the scene");
  CHECK(s.record.snapshot_mode == MSC_SNAPSHOT_NONE, "no snapshots by default");
  CHECK(s.device.kind == MSC_DEVICE_AUTO && s.ranks == 1, "device/ranks");
  CHECK(s.boundary[0] == MSC_BOUNDARY_PERIODIC, "periodic default");
  CHECK(msc_scene_has_free_grains(&s), "a grain not fixed is free");
  CHECK(fabs(msc_scene_min_radius(&s) - 1e-4) < 1e-18, "min radius");
  CHECK(strcmp(s.spec_json, minimal) == 0, "spec text kept verbatim");
  msc_scene_free(&s);
  CHECK(s.grains == NULL && s.n_grains == 0 && s.spec_json == NULL, "free re-initialises");
}

static void test_numbers(void) {
  /* 1e3 (a real to jansson) where an integer is expected, 16 (an integer) where a real is expected */
  const char *text = "{\"scene\": {\"domain\": {\"size\": [1e-3, 1e-3, 1e-3]},"
                     " \"fluids\": {\"liquid\": {\"density\": 1e3, \"viscosity\": 1e-3}},"
                     " \"grains\": [{\"center\": [5e-4, 5e-4, 5e-4], \"radius\": 1e-4, \"fixed\": true}]},"
                     " \"numerics\": {\"cells_per_radius\": 16, \"max_steps_per_stage\": 1e3},"
                     " \"record\": {\"every_steps\": 5E1}, \"device\": \"cuda:3\"}";
  msc_scene s;
  REQUIRE_VOID(parse(text, &s) == 0);
  CHECK(s.liquid.density == 1000.0, "1e3 density %g", s.liquid.density);
  CHECK(s.n_fluids == 1, "liquid only: one fluid (got %d)", s.n_fluids);
  CHECK(s.numerics.cells_per_radius == 16.0, "integer for a real");
  CHECK(s.numerics.max_steps_per_stage == 1000, "1e3 for an integer: %ld", s.numerics.max_steps_per_stage);
  CHECK(s.record.every_steps == 50, "5E1 for an integer");
  CHECK(s.device.kind == MSC_DEVICE_CUDA && s.device.index == 3, "cuda:3");
  CHECK(!msc_scene_has_free_grains(&s), "fixed grain only");
  CHECK(!s.record.clusters, "no clusters for one fluid");
  msc_scene_free(&s);
}

static void test_features(void) {
  const char *text =
      "{\"name\": \"features\", \"version\": 1, \"description\": \"every key once\","
      " \"scene\": {\"domain\": {\"size\": [4e-3, 2e-3, 2e-3], \"boundary\": [\"periodic\", \"wall\", "
      "\"wall\"],"
      "   \"origin\": [-2e-3, 0, 0]},"
      "  \"fluids\": {\"liquid\": {\"density\": 1000, \"viscosity\": 1e-3},"
      "   \"gas\": {\"density\": 1.2, \"viscosity\": 1.8e-5}, \"surface_tension\": 0.072},"
      "  \"materials\": {\"default\": {\"friction\": 0.3}, \"glass\": {\"density\": 2500, \"young_modulus\": "
      "6e10}},"
      "  \"grains\": [{\"center\": [-1e-3, 1e-3, 1e-3], \"radius\": 5e-4, \"material\": \"glass\","
      "    \"velocity\": [0, 0, 1e-3], \"angular_velocity\": [0, 1, 0], \"contact_angle_deg\": 30},"
      "   {\"center\": [1e-3, 1e-3, 1e-3], \"radius\": 5e-4, \"material\": {\"restitution\": 0.9}}],"
      "  \"walls\": [{\"normal\": [0, 0, 2], \"offset\": 0, \"servo_stress\": 1e3, \"contact_angle_deg\": "
      "60},"
      "   {\"normal\": [0, 0, -1], \"offset\": -2e-3, \"velocity\": [0, 0, -1e-4]}],"
      "  \"contact_angle_deg\": 50,"
      "  \"water\": {\"droplets\": [{\"center\": [0, 1e-3, 1e-3], \"radius\": 2e-4}],"
      "   \"seed_at_contacts\": {\"cutoff\": 1e-4, \"volume_each\": 1e-12}},"
      "  \"gravity\": [0, 0, -9.81]},"
      " \"numerics\": {\"dx\": 5e-5, \"interface_width_cells\": 5, \"lattice\": \"D3Q27\","
      "  \"phase_lattice\": \"D3Q15\", \"collision\": \"bgk\", \"viscosity_interpolation\": \"harmonic\","
      "  \"interface_force\": \"link\","
      "  \"equilibrium_tolerance\": 1e-5, \"max_steps_per_stage\": 500, \"surface_tension_lattice\": 0.005,"
      "  \"tau_liquid\": 0.7, \"mobility_lattice\": 0.02, \"density_ratio_lattice\": 100},"
      " \"protocol\": [{\"stage\": \"equilibrate\", \"name\": \"eq\", \"tolerance\": 1e-3, \"max_steps\": "
      "100},"
      "  {\"stage\": \"run\", \"duration\": 1e-3}, {\"stage\": \"hold\", \"steps\": 10},"
      "  {\"stage\": \"condense\", \"to_saturation\": 0.2, \"increments\": 3},"
      "  {\"stage\": \"evaporate\", \"to_volume\": 1e-12},"
      "  {\"stage\": \"wetting_path\", \"saturations\": [0.1, 0.3, 0.5]},"
      "  {\"stage\": \"drying_path\", \"saturations\": [0.4, 0.2]},"
      "  {\"stage\": \"compact\", \"stress\": 2e3}, {\"stage\": \"remove_walls\", \"walls\": [1, 0]},"
      "  {\"stage\": \"remove_walls\", \"walls\": \"all\"}],"
      " \"record\": {\"every_steps\": 10, \"snapshots\": {\"every_steps\": 100, \"fields\": [\"phi\", "
      "\"velocity\"]},"
      "  \"grains\": false, \"clusters\": true, \"stress\": false},"
      " \"device\": \"cpu\", \"ranks\": 2}";
  msc_scene s;
  REQUIRE_VOID(parse(text, &s) == 0);
  CHECK(strcmp(s.name, "features") == 0, "name");
  CHECK(s.boundary[1] == MSC_BOUNDARY_WALL && s.boundary[0] == MSC_BOUNDARY_PERIODIC, "boundaries");
  CHECK(s.origin[0] == -2e-3, "origin");
  CHECK(s.n_fluids == 2 && s.surface_tension == 0.072, "fluids");
  CHECK(s.default_material.friction == 0.3, "default material");
  CHECK(s.grains[0].material.density == 2500 && s.grains[0].material.friction == 0.3,
        "named material starts from the default");
  CHECK(s.grains[1].material.restitution == 0.9 && s.grains[1].material.density == 2650, "inline material");
  CHECK(s.grains[0].velocity[2] == 1e-3 && s.grains[0].angular_velocity[1] == 1.0, "grain motion");
  CHECK(msc_scene_grain_contact_angle(&s, 0) == 30 && msc_scene_grain_contact_angle(&s, 1) == 50, "angles");
  CHECK(s.n_walls == 2 && s.walls[0].normal[2] == 1.0, "wall normal normalised (%g)", s.walls[0].normal[2]);
  CHECK(s.walls[0].servo && s.walls[0].servo_stress == 1e3 && !s.walls[1].servo, "servo");
  CHECK(s.n_droplets == 1 && s.seed_at_contacts.enabled && s.seed_at_contacts.volume_each == 1e-12, "water");
  CHECK(s.gravity[2] == -9.81, "gravity");
  CHECK(s.numerics.dx == 5e-5 && s.numerics.lattice == MSC_LATTICE_D3Q27, "numerics");
  CHECK(s.numerics.phase_lattice == MSC_LATTICE_D3Q15 && s.numerics.collision == MSC_COLLISION_BGK,
        "lattices");
  CHECK(s.numerics.viscosity_interpolation == MSC_VISC_HARMONIC && s.numerics.tau_liquid == 0.7,
        "numerics 2");
  CHECK(s.numerics.density_ratio_lattice == 100, "density ratio");
  CHECK(s.numerics.link_force, "interface_force link");
  REQUIRE_VOID(s.n_stages == 10);
  CHECK(strcmp(s.stages[0].name, "eq") == 0 && s.stages[0].max_steps == 100, "stage 0");
  CHECK(s.stages[1].kind == MSC_STAGE_RUN && s.stages[1].duration == 1e-3, "run");
  CHECK(s.stages[2].kind == MSC_STAGE_HOLD && s.stages[2].steps == 10, "hold");
  CHECK(s.stages[3].to_saturation == 0.2 && s.stages[3].increments == 3, "condense");
  CHECK(s.stages[4].to_volume == 1e-12 && s.stages[4].increments == 4, "evaporate");
  CHECK(s.stages[5].n_saturations == 3 && s.stages[5].saturations[2] == 0.5, "wetting path");
  CHECK(s.stages[7].stress == 2e3, "compact");
  CHECK(s.stages[8].n_walls == 2 && s.stages[8].walls[0] == 1, "remove walls list");
  CHECK(s.stages[9].n_walls == -1 && s.stages[9].walls == NULL, "remove walls all");
  CHECK(s.record.snapshot_mode == MSC_SNAPSHOT_EVERY && s.record.snapshot_every_steps == 100, "snapshots");
  CHECK(s.record.snapshot_fields == (MSC_FIELD_PHI | MSC_FIELD_VELOCITY), "fields");
  CHECK(!s.record.grains && s.record.clusters && !s.record.stress, "record flags");
  CHECK(s.device.kind == MSC_DEVICE_CPU && s.ranks == 2, "device");
  msc_scene copy;
  msc_error e;
  REQUIRE_VOID(msc_scene_copy(&copy, &s, &e) == 0);
  msc_scene_free(&s);
  CHECK(copy.stages[5].saturations[1] == 0.3 && copy.stages[8].walls[1] == 0, "deep copy of stage arrays");
  msc_scene_free(&copy);
}

static void test_triplet(void) {
  /* the reference triplet: 8.3 mm between centres, R = 4.4 mm, overlap 0.5 mm (11.4 % of R): accepted */
  const char *text =
      "{\"scene\": {\"domain\": {\"size\": [30e-3, 20e-3, 12e-3]},"
      " \"fluids\": {\"liquid\": {\"density\": 1000, \"viscosity\": 1e-3},"
      "  \"gas\": {\"density\": 1.2, \"viscosity\": 1.8e-5}, \"surface_tension\": 0.072},"
      " \"grains\": [{\"center\": [10.85e-3, 8e-3, 6e-3], \"radius\": 4.4e-3, \"fixed\": true},"
      "  {\"center\": [19.15e-3, 8e-3, 6e-3], \"radius\": 4.4e-3, \"fixed\": true},"
      "  {\"center\": [15e-3, 15.188e-3, 6e-3], \"radius\": 4.4e-3, \"fixed\": true}],"
      " \"contact_angle_deg\": 50}}";
  msc_scene s;
  CHECK(parse(text, &s) == 0, "triplet refused");
  msc_scene_free(&s);
  /* the same pair free: refused (overlap beyond 5 % of R) */
  const char *free_pair = "{\"scene\": {\"domain\": {\"size\": [30e-3, 20e-3, 12e-3]},"
                          " \"grains\": [{\"center\": [10.85e-3, 8e-3, 6e-3], \"radius\": 4.4e-3},"
                          "  {\"center\": [19.15e-3, 8e-3, 6e-3], \"radius\": 4.4e-3}]}}";
  CHECK(msc_spec_parse(free_pair, strlen(free_pair), &s, &errs) != 0, "free overlapping pair accepted");
  CHECK(errs.count == 1 && strcmp(errs.items[0].path, "/scene/grains/1/center") == 0, "free pair path %s",
        errs.count ? errs.items[0].path : "-");
}

static void test_several_errors(void) {
  const char *text = "{\"nmae\": \"x\", \"scene\": {\"domain\": {\"size\": [1e-3, \"a\", 1e-3]},"
                     " \"grains\": [{\"center\": [5e-4, 5e-4, 5e-4], \"radius\": 1e-4, \"fixd\": true}]},"
                     " \"device\": \"gpu\"}";
  msc_scene s;
  CHECK(msc_spec_parse(text, strlen(text), &s, &errs) != 0, "accepted");
  CHECK(errs.count == 4, "expected 4 errors at once, got %d", errs.count);
  const char *want[] = {"/nmae", "/scene/domain/size/1", "/scene/grains/0/fixd", "/device"};
  for (int i = 0; i < 4 && i < errs.count; i++)
    CHECK(strcmp(errs.items[i].path, want[i]) == 0, "error %d at %s, expected %s", i, errs.items[i].path,
          want[i]);
  CHECK(errs.count > 0 && strstr(errs.items[0].message, "did you mean \"name\"") != NULL, "suggestion: %s",
        errs.items[0].message);
  char buf[2048];
  size_t n = msc_spec_errors_format(&errs, buf, sizeof buf);
  CHECK(n > 0 && strstr(buf, "/scene/grains/0/fixd: unknown key") != NULL, "formatted: %s", buf);
  CHECK(s.grains == NULL && s.spec_json == NULL, "a refused spec leaves nothing allocated");
  /* many errors: the list caps and counts the rest */
  char big[16384];
  size_t used = (size_t)snprintf(big, sizeof big, "{");
  for (int i = 0; i < 40; i++) used += (size_t)snprintf(big + used, sizeof big - used, "\"bad%d\": 1, ", i);
  snprintf(big + used, sizeof big - used, "\"scene\": {}}");
  CHECK(msc_spec_parse(big, strlen(big), &s, &errs) != 0, "accepted");
  CHECK(errs.count == MSC_SPEC_MAX_ERRORS && errs.dropped > 0, "cap: %d stored, %d dropped", errs.count,
        errs.dropped);
}

static void test_misc(void) {
  msc_scene s;
  /* a missing file names the path */
  CHECK(msc_spec_load_file("/nonexistent/spec.json", &s, &errs) != 0 && errs.count == 1 &&
            strstr(errs.items[0].message, "/nonexistent/spec.json"),
        "missing file");
  /* strings with brackets do not count as nesting */
  const char *text =
      "{\"name\": \"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\\\"{{{{\", \"scene\": {\"domain\": {\"size\": "
      "[1e-3, 1e-3, 1e-3]}, \"grains\": [{\"center\": [5e-4, 5e-4, 5e-4], \"radius\": 1e-4}]}}";
  CHECK(parse(text, &s) == 0, "brackets inside strings");
  msc_scene_free(&s);
  /* exactly 32 levels is accepted by the depth check (then refused for its content, not its depth) */
  char deep[256];
  size_t k = (size_t)snprintf(deep, sizeof deep, "{\"scene\": ");
  for (int i = 0; i < 31; i++) deep[k++] = '[';
  for (int i = 0; i < 31; i++) deep[k++] = ']';
  deep[k++] = '}';
  deep[k] = '\0';
  CHECK(msc_spec_parse(deep, k, &s, &errs) != 0 && strstr(errs.items[0].message, "nesting") == NULL,
        "32 levels: %s", errs.items[0].message);
  CHECK(strcmp(msc_stage_kind_name(MSC_STAGE_DRYING_PATH), "drying_path") == 0, "stage names");
  /* a quoted word cut inside a multi-byte character still gives a valid UTF-8 message */
  char utf[512];
  size_t u = (size_t)snprintf(utf, sizeof utf, "{\"device\": \"a");
  for (int i = 0; i < 30; i++) u += (size_t)snprintf(utf + u, sizeof utf - u, "\xc3\xa9");
  snprintf(utf + u, sizeof utf - u, "\", \"scene\": {}}");
  CHECK(msc_spec_parse(utf, strlen(utf), &s, &errs) != 0, "accepted");
  bool utf_ok = true;
  for (int i = 0; i < errs.count; i++) {
    json_t *j = json_string(errs.items[i].message);
    if (!j) utf_ok = false;
    json_decref(j);
  }
  CHECK(utf_ok, "messages are valid UTF-8");
  /* a NULL errs list is allowed */
  CHECK(msc_spec_parse("{", 1, &s, NULL) != 0, "NULL errs");
  /* validation of a scene built in C */
  msc_scene_init(&s);
  msc_error e;
  CHECK(msc_scene_validate(&s, &e) != 0 && strcmp(e.path, "/scene") == 0, "empty dry scene refused: %s",
        e.path);
  msc_scene_free(&s);
}

/* Every prefix of a valid spec is refused cleanly (run under the sanitizers in CI): no crash, no leak, an
 * error with a line and column. */
static void test_truncations(const char *dir_path) {
  char path[4096];
  snprintf(path, sizeof path, "%s/doublet.json", dir_path);
  FILE *f = fopen(path, "rb");
  CHECK(f != NULL, "cannot open %s", path);
  if (!f) return;
  static char text[1 << 16];
  size_t len = fread(text, 1, sizeof text - 1, f);
  fclose(f);
  text[len] = '\0';
  int refused = 0;
  size_t end = len;
  while (end > 0 && (text[end - 1] == '\n' || text[end - 1] == ' ')) end--;
  for (size_t n = 0; n < end; n++) {
    msc_scene s;
    if (msc_spec_parse(text, n, &s, &errs) != 0) {
      refused++;
      if (errs.count < 1) CHECK(0, "prefix %zu refused without an error", n);
    } else {
      msc_scene_free(&s);
    }
  }
  CHECK(refused == (int)end, "every proper prefix refused (%d of %zu)", refused, end);
}

int main(int argc, char **argv) {
  const char *examples = argc > 1 ? argv[1] : MSC_API_DIR "/examples";
  test_examples(examples);
  test_defaults();
  test_numbers();
  test_features();
  test_triplet();
  test_several_errors();
  test_misc();
  test_truncations(examples);
  return msc_check_summary();
}
