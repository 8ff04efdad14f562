/* LD_PRELOAD shim for glretrace under Xvfb: glretrace creates its window at 32x32 and only
 * grows it later, so the first frame (and every readback before the first resize) comes out
 * wrong. This creates every top-level window at TV_WINDOW_WIDTH x TV_WINDOW_HEIGHT instead,
 * the size the captured program's drawable had. glretrace then still resizes the window
 * to that size and waits for the ConfigureNotify event an unchanged size never sends, so a
 * resize to the forced size also moves the window by a pixel, which sends one (with the
 * requested size, as glretrace's resizeWindow() checks). Xlib types are declared by hand
 * so no development headers are needed. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdlib.h>

typedef unsigned long XID;
typedef XID (*create_fn)(void *, XID, int, int, unsigned int, unsigned int, unsigned int,
                         int, unsigned int, void *, unsigned long, void *);

XID XCreateWindow(void *dpy, XID parent, int x, int y, unsigned int width, unsigned int height,
                  unsigned int border, int depth, unsigned int cls, void *visual,
                  unsigned long mask, void *attrs)
{
    static create_fn real;
    const char *w = getenv("TV_WINDOW_WIDTH"), *h = getenv("TV_WINDOW_HEIGHT");
    if (!real)
        real = (create_fn)dlsym(RTLD_NEXT, "XCreateWindow");
    if (w && h && atoi(w) > 0 && atoi(h) > 0) {
        width = (unsigned int)atoi(w);
        height = (unsigned int)atoi(h);
    }
    return real(dpy, parent, x, y, width, height, border, depth, cls, visual, mask, attrs);
}

typedef int (*resize_fn)(void *, XID, unsigned int, unsigned int);
extern int XMoveWindow(void *, XID, int, int);

int XResizeWindow(void *dpy, XID window, unsigned int width, unsigned int height)
{
    static resize_fn real;
    static int shift;
    const char *w = getenv("TV_WINDOW_WIDTH"), *h = getenv("TV_WINDOW_HEIGHT");
    int status;
    if (!real)
        real = (resize_fn)dlsym(RTLD_NEXT, "XResizeWindow");
    status = real(dpy, window, width, height);
    if (w && h && (unsigned int)atoi(w) == width && (unsigned int)atoi(h) == height) {
        shift ^= 1;
        XMoveWindow(dpy, window, shift, 0);
    }
    return status;
}
