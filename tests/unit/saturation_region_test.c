/* The sample region of the degree of saturation and the water content (docs/observables.md, "The sample
 * region"; issue 5):
 *  1. the grains' volume inside a box (msc_sphere_box_volume) against closed forms: whole, half, quarter and
 *     eighth spheres, spherical caps cut by an x, a y or a z face, periodic images, a box spanning the
 * period;
 *  2. seeding by target_saturation over an explicit box that cuts grains through their centres: the seeded
 *     water is S_r (V_box - V_grains in the box) with the grains' share known in closed form (halves);
 *  3. a doublet run with a box region that cuts both grains: the first record's S_r = V_w / V_void and
 *     theta_w = V_w / V_total with V_void, V_total the fluid and all volume of the box, each cell counting
 *     with its share of the box, summed here by hand from the solid rule (a cell is solid when its centre
 *     lies inside a grain), to 1e-12; the results file's attributes name the region; a "domain" region
 *     gives the whole domain's values;
 *  4. a packing seeded by target_saturation in a domain about twice the sample's side: the measured S_r (over
 *     the packing's box) is the target to within the lattice's voxelisation of the grains (bound 1 %). Over
 *     the domain's pores, as before this change, the same spec would seed about 11 times the water (from the
 *     porosity: (V_domain - V_grains) / (V_sample - V_grains)). */
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "meniscus/dem.h"
#include "meniscus/run.h"
#include "meniscus/scene.h"
#include "meniscus_api/spec.h"

static double ball(double r) {
  return 4.0 / 3.0 * M_PI * r * r * r;
}

/* a cap of height h of a sphere of radius r */
static double cap(double r, double h) {
  return M_PI * h * h * (3.0 * r - h) / 3.0;
}

static void part_volumes(void) {
  const double c[3] = {0.3, -0.2, 0.1}, r = 0.5;
  const bool none[3] = {false, false, false};
  const double big = 10.0;
  double lo[3], hi[3];
  for (int a = 0; a < 3; a++) lo[a] = c[a] - big, hi[a] = c[a] + big;
  CHECK(msc_sphere_box_volume(c, r, lo, hi, none, NULL) == ball(r), "a sphere inside the box counts whole");
  for (int a = 0; a < 3; a++) {
    double l[3], h[3];
    memcpy(l, lo, sizeof l), memcpy(h, hi, sizeof h);
    l[a] = c[a]; /* through the centre */
    char what[64];
    snprintf(what, sizeof what, "half sphere, face across axis %d", a);
    CHECK_REL(msc_sphere_box_volume(c, r, l, h, none, NULL), 0.5 * ball(r), 1e-12, what);
    l[a] = c[a] + 0.3 * r; /* a cap of height 0.7 r */
    snprintf(what, sizeof what, "cap h = 0.7 r, face across axis %d", a);
    /* a face across y or z: the section is a segment, integrated numerically (measured 1.1e-12) */
    CHECK_REL(msc_sphere_box_volume(c, r, l, h, none, NULL), cap(r, 0.7 * r), 1e-11, what);
    memcpy(l, lo, sizeof l);
    h[a] = c[a] - 0.8 * r;
    snprintf(what, sizeof what, "cap h = 0.2 r, high face across axis %d", a);
    CHECK_REL(msc_sphere_box_volume(c, r, l, h, none, NULL), cap(r, 0.2 * r), 1e-11, what);
  }
  {
    double l[3], h[3];
    memcpy(l, lo, sizeof l), memcpy(h, hi, sizeof h);
    l[1] = c[1], l[2] = c[2];
    CHECK_REL(msc_sphere_box_volume(c, r, l, h, none, NULL), 0.25 * ball(r), 1e-12, "quarter sphere (y, z)");
    h[0] = c[0];
    CHECK_REL(msc_sphere_box_volume(c, r, l, h, none, NULL), 0.125 * ball(r), 1e-12, "eighth sphere");
  }
  /* periodic along x with period 2: the sphere centred at x = 0.1 pokes across x = 0 (its image at 2.1) */
  {
    const double cp[3] = {0.1, 0.0, 0.0}, period[3] = {2.0, 0.0, 0.0};
    const bool px[3] = {true, false, false};
    double l[3] = {0.0, -big, -big}, h[3] = {2.0, big, big};
    CHECK_REL(msc_sphere_box_volume(cp, r, l, h, px, period), ball(r), 1e-12,
              "box spanning the period: the whole sphere");
    h[0] = 1.0; /* [0, 1]: the sphere's part at x >= 0, its image's part below 1 is empty */
    CHECK_REL(msc_sphere_box_volume(cp, r, l, h, px, period), ball(r) - cap(r, 0.4), 1e-12,
              "periodic half-period box: what lies at x >= 0");
    l[0] = 1.5; /* [1.5, 2]: the image's cap of height 0.4 beyond 2 - 0.4 */
    h[0] = 2.0;
    CHECK_REL(msc_sphere_box_volume(cp, r, l, h, px, period), cap(r, 0.4), 1e-12,
              "periodic box [1.5, 2]: the image's cap");
  }
}

/* 2. seeding: four equal grains on a line along x at y = z = 0.5 mm, touching (gap 2 um < cutoff 5 um), the
 * box [x0, x1] x [0.5 mm, 1 mm] x [0, 1 mm]: each grain is cut in half by y = 0.5 mm, and the box's x faces
 * sit beyond the first and last grain, so the grains' share is half their volume */
static void part_seeding(void) {
  msc_scene s;
  msc_scene_init(&s);
  for (int a = 0; a < 3; a++) s.size[a] = 1e-3, s.boundary[a] = MSC_BOUNDARY_WALL;
  const double R = 50e-6;
  msc_grain g[4];
  memset(g, 0, sizeof g);
  for (int i = 0; i < 4; i++) {
    g[i].center[0] = 2e-4 + i * (2 * R + 2e-6);
    g[i].center[1] = g[i].center[2] = 5e-4;
    g[i].radius = R;
    g[i].fixed = true;
    g[i].material = s.default_material;
    g[i].contact_angle_deg = NAN;
  }
  s.grains = g;
  s.n_grains = 4;
  s.seed_at_contacts.enabled = true;
  s.seed_at_contacts.cutoff = 5e-6;
  s.seed_at_contacts.target_saturation = 0.05;
  s.saturation_region.rule = MSC_REGION_BOX;
  const double lo[3] = {1e-4, 5e-4, 0.0}, hi[3] = {7e-4, 1e-3, 1e-3};
  memcpy(s.saturation_region.lo, lo, sizeof lo);
  memcpy(s.saturation_region.hi, hi, sizeof hi);
  msc_error err;
  msc_bridge *b = NULL;
  int nb = 0;
  int rc = msc_dem_seed_at_contacts(&s, &b, &nb, &err);
  CHECK(rc == 0 && nb == 3, "seeding: rc %d, %d bridges (want 3): %s", rc, nb, rc ? err.message : "");
  double total = 0.0;
  for (int k = 0; k < nb; k++) total += b[k].volume;
  const double vbox = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
  CHECK_REL(total, 0.05 * (vbox - 4 * 0.5 * ball(R)), 1e-12, "seeded water = S_r (V_box - V_grains in it)");
  CHECK_REL(msc_scene_sample_pore_volume(&s), vbox - 2.0 * ball(R), 1e-12, "the box's pore volume");
  free(b);
  s.saturation_region.rule = MSC_REGION_DOMAIN; /* the domain: as before, S_r (V_domain - V_grains) */
  rc = msc_dem_seed_at_contacts(&s, &b, &nb, &err);
  total = 0.0;
  for (int k = 0; rc == 0 && k < nb; k++) total += b[k].volume;
  CHECK(rc == 0, "seeding over the domain: %s", err.message);
  CHECK_REL(total, 0.05 * (1e-9 - 4 * ball(R)), 1e-12, "seeded water over the domain region");
  free(b);
  s.grains = NULL; /* on the stack */
  s.n_grains = 0;
  msc_scene_free(&s);
}

typedef struct first_record {
  int n;
  double saturation, water_content, volume_liquid;
} first_record;

static void on_record(void *u, const msc_record *r) {
  first_record *f = u;
  if (f->n++ > 0) return;
  f->saturation = r->saturation;
  f->water_content = r->water_content;
  f->volume_liquid = r->volume_liquid;
}

static int run_spec(const char *text, const char *out, first_record *f, msc_scene *scene) {
  msc_spec_errors errs;
  msc_spec_errors_clear(&errs);
  if (msc_spec_parse(text, strlen(text), scene, &errs)) {
    char buf[2048];
    msc_spec_errors_format(&errs, buf, sizeof buf);
    fprintf(stderr, "spec refused:\n%s", buf);
    return -1;
  }
  memset(f, 0, sizeof *f);
  msc_run_options opt;
  memset(&opt, 0, sizeof opt);
  opt.result_path = out;
  opt.device_index = -1;
  opt.threads = 1;
  opt.cb.user = f;
  opt.cb.on_record = on_record;
  msc_run_status st;
  msc_error err;
  msc_error_clear(&err);
  if (msc_run_execute(scene, &opt, &st, &err) || st != MSC_RUN_SUCCEEDED) {
    fprintf(stderr, "run failed (%s): %s %s\n", msc_run_status_name(st), err.path, err.message);
    return -1;
  }
  return 0;
}

static const char *const doublet_fmt =
    "{\"name\": \"sr-doublet\", \"scene\": {"
    " \"domain\": {\"size\": [6.0e-3, 3.0e-3, 3.0e-3], \"boundary\": \"periodic\"},"
    " \"fluids\": {\"liquid\": {\"density\": 1000.0, \"viscosity\": 1.0e-3},"
    "  \"gas\": {\"density\": 1.2, \"viscosity\": 1.8e-5}, \"surface_tension\": 0.072},"
    " \"grains\": [{\"center\": [1.95e-3, 1.5e-3, 1.5e-3], \"radius\": 1.0e-3, \"fixed\": true},"
    "  {\"center\": [4.05e-3, 1.5e-3, 1.5e-3], \"radius\": 1.0e-3, \"fixed\": true}],"
    " \"contact_angle_deg\": 40, \"water\": {\"bridges\": [{\"grains\": [0, 1], \"volume\": 5.0e-11}]}%s},"
    " \"numerics\": {\"cells_per_radius\": 16},"
    " \"protocol\": [{\"stage\": \"run\", \"steps\": 2}], \"record\": {\"every_steps\": 1}}";

/* 3. the doublet with a box that cuts both grains (x faces at 1.0 and 4.6 mm, y and z faces inside them) */
static int part_run(const char *dir) {
  char text[4096], out[512];
  const double lo[3] = {1.0e-3, 0.6e-3, 0.7e-3}, hi[3] = {4.6e-3, 2.5e-3, 2.2e-3};
  snprintf(text, sizeof text, doublet_fmt,
           ", \"saturation_region\": {\"lo\": [1.0e-3, 0.6e-3, 0.7e-3], \"hi\": [4.6e-3, 2.5e-3, 2.2e-3]}");
  snprintf(out, sizeof out, "%s/box.h5", dir);
  msc_scene scene;
  first_record f;
  REQUIRE(run_spec(text, out, &f, &scene) == 0, "the doublet with a box region runs");
  msc_run_report rep;
  msc_error err;
  REQUIRE(msc_run_prepare(&scene, &rep, &err) == 0, "prepare: %s", err.message);
  const msc_lattice_params *l = &rep.lattice;
  const double dx = l->dx_si, cell = dx * dx * dx;
  /* a cell counts with its share of the box: the product over axes of its overlap with [lo, hi) */
  double n_region = 0.0, n_void = 0.0;
  long n_fluid = 0;
  for (int z = 0; z < l->n[2]; z++)
    for (int y = 0; y < l->n[1]; y++)
      for (int x = 0; x < l->n[0]; x++) {
        const int ijk[3] = {x, y, z};
        double p[3], share = 1.0;
        bool solid = false;
        for (int a = 0; a < 3; a++) {
          const double c0 = l->origin[a] + ijk[a] * dx, c1 = c0 + dx;
          p[a] = c0 + 0.5 * dx;
          share *= fmax(fmin(hi[a], c1) - fmax(lo[a], c0), 0.0) / dx;
        }
        for (int g = 0; g < scene.n_grains; g++) {
          double d2 = 0.0;
          for (int a = 0; a < 3; a++) {
            double d = p[a] - scene.grains[g].center[a];
            d -= scene.size[a] * round(d / scene.size[a]); /* periodic */
            d2 += d * d;
          }
          solid = solid || d2 < scene.grains[g].radius * scene.grains[g].radius;
        }
        n_fluid += !solid;
        n_region += share;
        if (!solid) n_void += share;
      }
  printf("lattice %d x %d x %d, dx %.4g m: region %.6g cells of volume, %.6g of them fluid (of %ld fluid "
         "cells)\n",
         l->n[0], l->n[1], l->n[2], dx, n_region, n_void, n_fluid);
  CHECK(n_void < n_region && n_void > 0 && n_region < (double)l->n[0] * l->n[1] * l->n[2],
        "the box cuts the grains and is smaller than the domain");
  CHECK_REL(n_region * cell, (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]), 1e-12,
            "the cells' shares add up to the box's volume");
  CHECK(f.n >= 1, "records: %d", f.n);
  CHECK_REL(f.saturation, f.volume_liquid / (n_void * cell), 1e-12, "S_r = V_w / V_void(box), first record");
  CHECK_REL(f.water_content, f.volume_liquid / (n_region * cell), 1e-12, "theta_w = V_w / V_total(box)");
  CHECK_REL(f.volume_liquid, 5.0e-11, 1e-6, "V_w = the bridge's volume (all the liquid)");
  CHECK(rep.saturation_known && rep.saturation_rule == MSC_REGION_BOX, "report: the box rule");
  for (int a = 0; a < 3; a++)
    CHECK(fabs(rep.saturation_cells_lo[a] * dx + l->origin[a] - lo[a]) <= 1e-12 * dx &&
              fabs(rep.saturation_cells_hi[a] * dx + l->origin[a] - hi[a]) <= 1e-12 * dx,
          "report: cells [%g, %g) along %d", rep.saturation_cells_lo[a], rep.saturation_cells_hi[a], a);
  /* the results file names the region on /series/saturation */
  hid_t file = H5Fopen(out, H5F_ACC_RDONLY, H5P_DEFAULT);
  CHECK(file >= 0, "open %s", out);
  if (file >= 0) {
    const char *sets[3] = {"/series/saturation", "/series/water_content", "/stages/saturation"};
    for (int k = 0; k < 3; k++) {
      hid_t ds = H5Dopen2(file, sets[k], H5P_DEFAULT);
      double cells = 0.0, rlo[3] = {0, 0, 0};
      hid_t at = ds >= 0 ? H5Aopen(ds, "region_cells", H5P_DEFAULT) : -1;
      if (at >= 0) H5Aread(at, H5T_NATIVE_DOUBLE, &cells), H5Aclose(at);
      at = ds >= 0 ? H5Aopen(ds, "region_lo", H5P_DEFAULT) : -1;
      if (at >= 0) H5Aread(at, H5T_NATIVE_DOUBLE, rlo), H5Aclose(at);
      CHECK(fabs(cells - n_region) <= 1e-12 * n_region, "%s: attribute region_cells %.17g, by hand %.17g",
            sets[k], cells, n_region);
      for (int a = 0; a < 3; a++)
        CHECK(fabs(rlo[a] - lo[a]) <= 1e-12 * dx, "%s: region_lo[%d] %g", sets[k], a, rlo[a]);
      if (ds >= 0) H5Dclose(ds);
    }
    H5Fclose(file);
  }
  msc_scene_free(&scene);

  /* "domain": the whole box's void and volume */
  snprintf(text, sizeof text, doublet_fmt, ", \"saturation_region\": \"domain\"");
  snprintf(out, sizeof out, "%s/domain.h5", dir);
  first_record fd;
  REQUIRE(run_spec(text, out, &fd, &scene) == 0, "the doublet with the domain region runs");
  const double n_all = (double)l->n[0] * l->n[1] * l->n[2];
  CHECK_REL(fd.saturation, fd.volume_liquid / (n_fluid * cell), 1e-12, "S_r over the domain's void");
  CHECK_REL(fd.water_content, fd.volume_liquid / (n_all * cell), 1e-12, "theta_w over the domain");
  msc_scene_free(&scene);
  unlink(out);
  snprintf(out, sizeof out, "%s/box.h5", dir);
  unlink(out);
  return 0;
}

/* 4. a packing of 8 grains (porosity 0.6) in a domain twice its side, seeded to S_r 0.05 */
static int part_packing(const char *dir) {
  const char *text =
      "{\"name\": \"sr-packing\", \"scene\": {"
      " \"domain\": {\"size\": [3.6e-4, 3.6e-4, 3.6e-4], \"boundary\": \"wall\"},"
      " \"fluids\": {\"liquid\": {\"density\": 1000.0, \"viscosity\": 1.0e-3},"
      "  \"gas\": {\"density\": 1.2, \"viscosity\": 1.8e-5}, \"surface_tension\": 0.072},"
      " \"packing\": {\"count\": 8, \"diameter_min\": 8e-5, \"diameter_max\": 9e-5, \"seed\": 1,"
      "  \"target_porosity\": 0.6},"
      " \"contact_angle_deg\": 20, \"water\": {\"seed_at_contacts\": {\"cutoff\": 5e-6, "
      "\"target_saturation\": "
      "0.05}}},"
      " \"numerics\": {\"cells_per_radius\": 10},"
      " \"protocol\": [{\"stage\": \"run\", \"steps\": 1}], \"record\": {\"every_steps\": 1}}";
  char out[512];
  snprintf(out, sizeof out, "%s/packing.h5", dir);
  msc_scene scene;
  first_record f;
  REQUIRE(run_spec(text, out, &f, &scene) == 0, "the seeded packing runs");
  unlink(out);
  CHECK(f.n >= 1, "records: %d", f.n);
  /* the lattice's voxelised grains against the seeding's exact ones: measured 0.09 % */
  CHECK_REL(f.saturation, 0.05, 0.01, "S_r of the packing's pores after seeding to 0.05");
  msc_scene_free(&scene);
  return 0;
}

int main(void) {
  part_volumes();
  part_seeding();
  char dir[] = "/tmp/msc_sr_XXXXXX";
  REQUIRE(mkdtemp(dir) != NULL, "mkdtemp");
  if (part_run(dir)) return 1;
  if (part_packing(dir)) return 1;
  rmdir(dir);
  return msc_check_summary();
}
