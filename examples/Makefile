# Example C programs, built against the INSTALLED piezolink (pkg-config piezolink).
# make -C examples            build
# make -C examples run        build and run (exit status 0 when the loop reached its target)
# PKG_CONFIG_PATH=PREFIX/lib/pkgconfig if piezolink is installed outside the default prefix
# (and PKG_CONFIG='pkg-config --define-variable=prefix=PREFIX' for a relocated install tree).
PKG_CONFIG ?= pkg-config
CC      ?= cc
CFLAGS  ?= -O2 -std=c17 -Wall -Wextra -Wpedantic
PC_CFLAGS := $(shell $(PKG_CONFIG) --cflags piezolink)
PC_LIBS   := $(shell $(PKG_CONFIG) --libs piezolink)

PROGRAMS = closed_loop

all: $(PROGRAMS)

closed_loop: closed_loop.c
	$(CC) $(CFLAGS) $(PC_CFLAGS) -o $@ $< $(PC_LIBS) -lm

run: all
	./closed_loop

clean:
	rm -f $(PROGRAMS)

.PHONY: all run clean
