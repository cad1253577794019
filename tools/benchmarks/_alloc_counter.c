/* Counts the Python allocator calls (object and mem domains) of each thread.
 *
 * CPython 3.11 has no allocation counter, and tracemalloc only sees live blocks (a
 * cycle's temporaries are freed before it ends), so the bench wraps the allocators:
 * every malloc/calloc/realloc increments a thread-local counter, then calls the
 * original.  beamrig_install() once (GIL held), beamrig_thread_allocations() from the
 * thread to measure.  Built and loaded by _allocations.py with ctypes.PyDLL. */
#include <Python.h>

static PyMemAllocatorEx original_obj, original_mem;
static __thread unsigned long long allocations;
static int installed;

static void *count_malloc(void *ctx, size_t size) {
    PyMemAllocatorEx *a = ctx;
    allocations++;
    return a->malloc(a->ctx, size);
}

static void *count_calloc(void *ctx, size_t nelem, size_t elsize) {
    PyMemAllocatorEx *a = ctx;
    allocations++;
    return a->calloc(a->ctx, nelem, elsize);
}

static void *count_realloc(void *ctx, void *ptr, size_t size) {
    PyMemAllocatorEx *a = ctx;
    allocations++;
    return a->realloc(a->ctx, ptr, size);
}

static void pass_free(void *ctx, void *ptr) {
    PyMemAllocatorEx *a = ctx;
    a->free(a->ctx, ptr);
}

void beamrig_install(void) {
    if (installed)
        return;
    installed = 1;
    PyMem_GetAllocator(PYMEM_DOMAIN_OBJ, &original_obj);
    PyMem_GetAllocator(PYMEM_DOMAIN_MEM, &original_mem);
    PyMemAllocatorEx obj = {&original_obj, count_malloc, count_calloc, count_realloc, pass_free};
    PyMemAllocatorEx mem = {&original_mem, count_malloc, count_calloc, count_realloc, pass_free};
    PyMem_SetAllocator(PYMEM_DOMAIN_OBJ, &obj);
    PyMem_SetAllocator(PYMEM_DOMAIN_MEM, &mem);
}

unsigned long long beamrig_thread_allocations(void) {
    return allocations;
}
