# Example C programs, built against the INSTALLED piezolink (pkg-config piezolink).
# make -C examples            build
# make -C examples run        build and run (exit status 0 when the loop reached its target)
# PKG_CONFIG_PATH=PREFIX/lib/pkgconfig if piezolink is installed outside the default prefix; the
# programs then find the library there by their RPATH (no LD_LIBRARY_PATH needed)
PKG_CONFIG ?= pkg-config
CC      ?= cc
CFLAGS  ?= -O2 -std=c17 -Wall -Wextra -Wpedantic
PC_CFLAGS := $(shell $(PKG_CONFIG) --cflags piezolink)
PC_LIBS   := $(shell $(PKG_CONFIG) --libs piezolink) -Wl,-rpath,$(shell $(PKG_CONFIG) --variable=libdir piezolink)

PROGRAMS = basic closed_loop sampled_pd state_feedback

all: $(PROGRAMS)

basic: basic.c
	$(CC) $(CFLAGS) $(PC_CFLAGS) -o $@ $< $(PC_LIBS) -lm

closed_loop: closed_loop.c
	$(CC) $(CFLAGS) $(PC_CFLAGS) -o $@ $< $(PC_LIBS) -lm

sampled_pd: sampled_pd.c
	$(CC) $(CFLAGS) $(PC_CFLAGS) -o $@ $< $(PC_LIBS) -lm

state_feedback: state_feedback.c
	$(CC) $(CFLAGS) $(PC_CFLAGS) -o $@ $< $(PC_LIBS) -lm

run: all
	./basic
	./closed_loop
	./sampled_pd
	@[ -n "$(GAIN)" ] || { echo "make run: set GAIN=K.mat (a state-feedback gain, e.g. from python/lqr_gain.py)"; exit 1; }
	./state_feedback $(GAIN)

clean:
	rm -f $(PROGRAMS)

.PHONY: all run clean
