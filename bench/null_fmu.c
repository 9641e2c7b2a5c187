/* A do-nothing FMI 2.0 co-simulation binary for bench/bench_fmu.py: every call returns fmi2OK
 * at once (reads give zeros), so an fmpy loop over it costs what the host itself costs: the
 * floor under any FMU's communication step in that host. */
#include <stddef.h>
#include <string.h>

#define X __attribute__((visibility("default")))
typedef void* C;
static int instance;

X const char* fmi2GetTypesPlatform(void) { return "default"; }
X const char* fmi2GetVersion(void) { return "2.0"; }
X C fmi2Instantiate(const char* a, int b, const char* c, const char* d, const void* e, int f, int g)
{ (void)a; (void)b; (void)c; (void)d; (void)e; (void)f; (void)g; return &instance; }
X void fmi2FreeInstance(C c) { (void)c; }
X int fmi2SetDebugLogging(C c, int a, size_t n, const char* const* s) { (void)c; (void)a; (void)n; (void)s; return 0; }
X int fmi2SetupExperiment(C c, int a, double b, double d, int e, double f)
{ (void)c; (void)a; (void)b; (void)d; (void)e; (void)f; return 0; }
X int fmi2EnterInitializationMode(C c) { (void)c; return 0; }
X int fmi2ExitInitializationMode(C c) { (void)c; return 0; }
X int fmi2Terminate(C c) { (void)c; return 0; }
X int fmi2Reset(C c) { (void)c; return 0; }
X int fmi2GetReal(C c, const unsigned* r, size_t n, double* v) { (void)c; (void)r; memset(v, 0, n * sizeof *v); return 0; }
X int fmi2GetInteger(C c, const unsigned* r, size_t n, int* v) { (void)c; (void)r; memset(v, 0, n * sizeof *v); return 0; }
X int fmi2GetBoolean(C c, const unsigned* r, size_t n, int* v) { (void)c; (void)r; memset(v, 0, n * sizeof *v); return 0; }
X int fmi2GetString(C c, const unsigned* r, size_t n, const char** v)
{ (void)c; (void)r; for (size_t i = 0; i < n; i++) v[i] = ""; return 0; }
X int fmi2SetReal(C c, const unsigned* r, size_t n, const double* v) { (void)c; (void)r; (void)n; (void)v; return 0; }
X int fmi2SetInteger(C c, const unsigned* r, size_t n, const int* v) { (void)c; (void)r; (void)n; (void)v; return 0; }
X int fmi2SetBoolean(C c, const unsigned* r, size_t n, const int* v) { (void)c; (void)r; (void)n; (void)v; return 0; }
X int fmi2SetString(C c, const unsigned* r, size_t n, const char** v) { (void)c; (void)r; (void)n; (void)v; return 0; }
X int fmi2GetFMUstate(C c, void** s) { (void)c; *s = &instance; return 0; }
X int fmi2SetFMUstate(C c, void* s) { (void)c; (void)s; return 0; }
X int fmi2FreeFMUstate(C c, void** s) { (void)c; *s = NULL; return 0; }
X int fmi2SerializedFMUstateSize(C c, void* s, size_t* n) { (void)c; (void)s; *n = 0; return 0; }
X int fmi2SerializeFMUstate(C c, void* s, char* b, size_t n) { (void)c; (void)s; (void)b; (void)n; return 0; }
X int fmi2DeSerializeFMUstate(C c, const char* b, size_t n, void** s) { (void)c; (void)b; (void)n; *s = &instance; return 0; }
X int fmi2GetDirectionalDerivative(C c, const unsigned* a, size_t b, const unsigned* d, size_t e, const double* f, double* g)
{ (void)c; (void)a; (void)b; (void)d; (void)e; (void)f; (void)g; return 3; }
X int fmi2SetRealInputDerivatives(C c, const unsigned* a, size_t n, const int* o, const double* v)
{ (void)c; (void)a; (void)n; (void)o; (void)v; return 3; }
X int fmi2GetRealOutputDerivatives(C c, const unsigned* a, size_t n, const int* o, double* v)
{ (void)c; (void)a; (void)n; (void)o; (void)v; return 3; }
X int fmi2DoStep(C c, double t, double h, int p) { (void)c; (void)t; (void)h; (void)p; return 0; }
X int fmi2CancelStep(C c) { (void)c; return 3; }
X int fmi2GetStatus(C c, int k, int* v) { (void)c; (void)k; (void)v; return 2; }
X int fmi2GetRealStatus(C c, int k, double* v) { (void)c; (void)k; (void)v; return 2; }
X int fmi2GetIntegerStatus(C c, int k, int* v) { (void)c; (void)k; (void)v; return 2; }
X int fmi2GetBooleanStatus(C c, int k, int* v) { (void)c; (void)k; (void)v; return 2; }
X int fmi2GetStringStatus(C c, int k, const char** v) { (void)c; (void)k; (void)v; return 2; }
