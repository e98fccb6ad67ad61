/* Embree 3 peer for `prism bench rays`: reads the same raw files (README.md, "Benchmark
 * files"), builds a BVH over the triangle soup and traces the rays with one ray per call
 * (rtcIntersect1 / rtcOccluded1) and with 16-ray packets (rtcIntersect16 / rtcOccluded16),
 * single-threaded. Prints one JSON object per mode with the same keys as `prism bench rays
 * --json`, so the figures and checksums compare directly; `build_ms` / `build_cpu_ms` are the
 * best of three builds in this process, wall clock / thread CPU time.
 *
 * Usage: trace MESH.tri RAYS closest|any [high]
 * Measurement only: not part of the product, built by bench/embree/run.sh. */
#include <embree3/rtcore.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* This thread's CPU time (with "threads=1" Embree builds on the calling thread), which other
 * processes on a busy machine disturb less than the wall clock. */
static double thread_cpu(void) {
  struct timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static float *read_floats(const char *path, size_t per, size_t *count) {
  FILE *f = fopen(path, "rb");
  if (!f) { perror(path); exit(2); }
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  if (n % (long)(4 * per)) { fprintf(stderr, "%s: bad size\n", path); exit(2); }
  float *v = malloc(n);
  if (fread(v, 1, n, f) != (size_t)n) { fprintf(stderr, "%s: short read\n", path); exit(2); }
  fclose(f);
  *count = n / (4 * per);
  return v;
}

int main(int argc, char **argv) {
  if (argc < 4) { fprintf(stderr, "usage: trace MESH.tri RAYS closest|any [high]\n"); return 2; }
  int any = strcmp(argv[3], "any") == 0;
  int high = argc > 4 && strcmp(argv[4], "high") == 0;
  size_t ntri, nray;
  float *tri = read_floats(argv[1], 9, &ntri);
  float *ray = read_floats(argv[2], 8, &nray);

  RTCDevice dev = rtcNewDevice("threads=1");
  double best_build = 1e30, best_build_cpu = 1e30;
  RTCScene scene = NULL;
  for (int rep = 0; rep < 3; rep++) {
    if (scene) rtcReleaseScene(scene);
    double t0 = now(), c0 = thread_cpu();
    scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(scene, high ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM);
    /* EMBREE_ROBUST=1: RTC_SCENE_FLAG_ROBUST, Embree's watertight mode (its Pluecker triangle
     * test and robust box test instead of Moeller-Trumbore), the guarantee Prism's kernels
     * always give. Not the default: the table compares Embree's default mode. */
    if (getenv("EMBREE_ROBUST") && atoi(getenv("EMBREE_ROBUST")))
      rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    float *vb = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, 3 * ntri);
    unsigned *ib = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, ntri);
    memcpy(vb, tri, 36 * ntri);
    for (unsigned i = 0; i < 3 * ntri; i++) ib[i] = i;
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene);
    double dt = now() - t0, dc = thread_cpu() - c0;
    if (dt < best_build) best_build = dt;
    if (dc < best_build_cpu) best_build_cpu = dc;
  }
  struct RTCIntersectContext ctx;
  /* Passes over the rays per mode, the best reported: TRACE_REPS, default 3 (as
   * `prism bench rays --reps`). */
  const char *reps_env = getenv("TRACE_REPS");
  int reps = reps_env ? atoi(reps_env) : 3;
  if (reps < 1) reps = 1;
  for (int packet = 0; packet < 2; packet++) {
    double best = 1e30;
    unsigned long hits = 0;
    double sum_t = 0;
    for (int rep = 0; rep < reps; rep++) {
      hits = 0;
      sum_t = 0;
      double t0 = now();
      if (!packet) {
        for (size_t i = 0; i < nray; i++) {
          const float *r = ray + 8 * i;
          struct RTCRayHit rh;
          rh.ray.org_x = r[0]; rh.ray.org_y = r[1]; rh.ray.org_z = r[2]; rh.ray.tnear = r[3];
          rh.ray.dir_x = r[4]; rh.ray.dir_y = r[5]; rh.ray.dir_z = r[6]; rh.ray.tfar = r[7];
          rh.ray.mask = -1; rh.ray.flags = 0; rh.ray.time = 0;
          rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
          rtcInitIntersectContext(&ctx);
          if (any) {
            rtcOccluded1(scene, &ctx, &rh.ray);
            hits += rh.ray.tfar < 0;
          } else {
            rtcIntersect1(scene, &ctx, &rh);
            if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) { hits++; sum_t += rh.ray.tfar; }
          }
        }
      } else {
        int valid[16];
        for (size_t i = 0; i < nray; i += 16) {
          struct RTCRayHit16 rh;
          for (int k = 0; k < 16; k++) {
            size_t j = i + k;
            valid[k] = j < nray ? -1 : 0;
            const float *r = ray + 8 * (j < nray ? j : nray - 1);
            rh.ray.org_x[k] = r[0]; rh.ray.org_y[k] = r[1]; rh.ray.org_z[k] = r[2]; rh.ray.tnear[k] = r[3];
            rh.ray.dir_x[k] = r[4]; rh.ray.dir_y[k] = r[5]; rh.ray.dir_z[k] = r[6]; rh.ray.tfar[k] = r[7];
            rh.ray.mask[k] = -1; rh.ray.flags[k] = 0; rh.ray.time[k] = 0;
            rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
          }
          rtcInitIntersectContext(&ctx);
          ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
          if (any) {
            rtcOccluded16(valid, scene, &ctx, &rh.ray);
            for (int k = 0; k < 16; k++) hits += valid[k] && rh.ray.tfar[k] < 0;
          } else {
            rtcIntersect16(valid, scene, &ctx, &rh);
            for (int k = 0; k < 16; k++)
              if (valid[k] && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID) { hits++; sum_t += rh.ray.tfar[k]; }
          }
        }
      }
      double dt = now() - t0;
      if (dt < best) best = dt;
    }
    printf("{\"engine\":\"embree3\",\"mode\":\"%s\",\"quality\":\"%s\",\"triangles\":%zu,\"rays\":%zu,"
           "\"query\":\"%s\",\"threads\":1,\"build_ms\":%.3f,\"build_cpu_ms\":%.3f,\"mrays_per_second\":%.3f,\"hits\":%lu,\"sum_t\":%.6f}\n",
           packet ? "packet16" : "single", high ? "high" : "medium", ntri, nray, any ? "any" : "closest",
           best_build * 1e3, best_build_cpu * 1e3, nray / best / 1e6, hits, sum_t);
  }
  rtcReleaseScene(scene);
  rtcReleaseDevice(dev);
  return 0;
}
