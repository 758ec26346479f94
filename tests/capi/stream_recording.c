/* stream_recording: a C99 program on the C API (hotfire/hotfire_c.h) as a bench's acquisition
 * program would use it. It streams a CSV recording (`hotfire detect`'s format: a time_ns column,
 * then one column per channel) to hotfired in batches, alternating the two matrix layouts, polls
 * the outputs as they come back and writes them in detect's outputs.csv columns, with every
 * double printed as %.17g (17 significant digits identify a double exactly, so the test compares
 * the numbers with tolerance 0), then the alarm events, then the run's summary counts.
 *
 *   stream_recording SERVER CONFIG.json RECORDING.csv RUN_ID BATCH OUT_OUTPUTS.csv OUT_EVENTS.txt
 *
 * The token comes from HOTFIRE_TOKEN (hotfire_connect's NULL token). Exit 0 on success, 1 with
 * the C API's status and message on stderr. tests/capi/test_c_api.py runs it. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hotfire/hotfire_c.h"

#define MAX_COLUMNS 64
#define MAX_LINE 8192

static int fail(const char* what, hotfire_status status) {
  fprintf(stderr, "stream_recording: %s: %s: %s\n", what, hotfire_status_name(status), hotfire_last_error());
  return 1;
}

static char* read_file(const char* path) {
  FILE* f = fopen(path, "rb");
  if (f == NULL) return NULL;
  size_t size = 0, capacity = 4096;
  char* text = malloc(capacity);
  size_t n;
  while (text != NULL && (n = fread(text + size, 1, capacity - size - 1, f)) > 0) {
    size += n;
    if (capacity - size < 2) {
      char* bigger = realloc(text, capacity * 2);
      if (bigger == NULL) free(text);
      text = bigger;
      capacity *= 2;
    }
  }
  fclose(f);
  if (text != NULL) text[size] = '\0';
  return text;
}

/* Splits `line` at commas in place (the recording has no quoted fields); the number of fields. */
static int split(char* line, char** fields, int max) {
  int n = 0;
  char* p = line;
  line[strcspn(line, "\r\n")] = '\0';
  while (n < max) {
    fields[n++] = p;
    char* comma = strchr(p, ',');
    if (comma == NULL) break;
    *comma = '\0';
    p = comma + 1;
  }
  return n;
}

/* Writes the outputs of `n` samples in detect's column order. */
static void write_rows(FILE* out, const int64_t* t_ns, const hotfire_output* outputs, int64_t n, int detectors) {
  for (int64_t i = 0; i < n; ++i) {
    fprintf(out, "%" PRId64, t_ns[i]);
    for (int d = 0; d < detectors; ++d) {
      const hotfire_output* o = &outputs[i * detectors + d];
      fprintf(out, ",%.17g,%.17g,%.17g,%.17g,%u,%u,%s,%s,%.17g,%.17g,%.17g,%u", o->residual, o->delta, o->s1, o->s2,
              (o->flags & HOTFIRE_FLAG_S1) ? 1u : 0u, (o->flags & HOTFIRE_FLAG_S2) ? 1u : 0u,
              hotfire_state_name(o->state), hotfire_input_fault_name(o->input_fault), o->estimate, o->nis,
              o->covariance, (o->flags & HOTFIRE_FLAG_DELTA_AT_FLOOR) ? 1u : 0u);
    }
    fputc('\n', out);
  }
}

/* Reads whatever outputs are there (waiting up to timeout_ms for the first) into `out`. */
static int drain_outputs(hotfire_session* session, FILE* out, int detectors, int32_t timeout_ms, int64_t* total) {
  enum { kChunk = 4096 };
  static int64_t t_ns[kChunk];
  static hotfire_output outputs[kChunk * 64];
  const int64_t max_samples = detectors > 64 ? (int64_t)kChunk * 64 / detectors : kChunk;
  int64_t n = 0;
  hotfire_status s = hotfire_session_read_outputs(session, t_ns, max_samples, outputs, kChunk * 64, timeout_ms, &n, NULL);
  if (s != HOTFIRE_OK) return fail("hotfire_session_read_outputs", s);
  write_rows(out, t_ns, outputs, n, detectors);
  *total += n;
  return 0;
}

int main(int argc, char** argv) {
  if (argc != 8) {
    fprintf(stderr, "usage: stream_recording SERVER CONFIG.json RECORDING.csv RUN_ID BATCH OUTPUTS.csv EVENTS.txt\n");
    return 2;
  }
  const char* server = argv[1];
  const int64_t batch = atoll(argv[5]);
  if (batch < 1 || batch > 100000) {
    fprintf(stderr, "stream_recording: BATCH must be in [1, 100000]\n");
    return 2;
  }
  if (hotfire_c_api_version() / 10000 != HOTFIRE_C_API_VERSION / 10000) {
    fprintf(stderr, "stream_recording: library C API %d, header %d\n", (int)hotfire_c_api_version(), HOTFIRE_C_API_VERSION);
    return 1;
  }
  char* config = read_file(argv[2]);
  if (config == NULL) {
    fprintf(stderr, "stream_recording: cannot read %s\n", argv[2]);
    return 1;
  }

  hotfire_client* client = NULL;
  hotfire_status s = hotfire_connect(server, NULL, NULL, 0, 0, &client);
  if (s != HOTFIRE_OK) return fail("hotfire_connect", s);
  hotfire_session* session = NULL;
  s = hotfire_session_open(client, argv[4], config, 1, &session);
  free(config);
  if (s != HOTFIRE_OK) return fail("hotfire_session_open", s);
  const int channels = hotfire_session_channel_count(session);
  const int detectors = hotfire_session_detector_count(session);

  FILE* in = fopen(argv[3], "r");
  FILE* out = fopen(argv[6], "w");
  if (in == NULL || out == NULL) {
    fprintf(stderr, "stream_recording: cannot open %s or %s\n", argv[3], argv[6]);
    return 1;
  }
  /* The recording's columns of the session's channels, in the session's order. */
  static char line[MAX_LINE];
  char* fields[MAX_COLUMNS];
  if (fgets(line, sizeof line, in) == NULL) return 1;
  const int columns = split(line, fields, MAX_COLUMNS);
  int column_of[MAX_COLUMNS];
  for (int c = 0; c < channels; ++c) {
    column_of[c] = -1;
    for (int j = 1; j < columns; ++j) {
      if (strcmp(fields[j], hotfire_session_channel_name(session, c)) == 0) column_of[c] = j;
    }
    if (column_of[c] < 0) {
      fprintf(stderr, "stream_recording: channel %s is not a column of %s\n", hotfire_session_channel_name(session, c), argv[3]);
      return 1;
    }
  }
  /* detect's header. */
  fputs("time_ns", out);
  for (int d = 0; d < detectors; ++d) {
    const char* n = hotfire_session_detector_name(session, d);
    fprintf(out, ",%s.residual,%s.delta,%s.s1,%s.s2,%s.%s,%s.%s,%s.state,%s.input_fault,%s.estimate,%s.nis,%s.covariance,%s.delta_at_floor",
            n, n, n, n, n, hotfire_session_flag_name(session, d, 1), n, hotfire_session_flag_name(session, d, 2), n, n, n,
            n, n, n);
  }
  fputc('\n', out);

  int64_t* t_ns = malloc(sizeof(int64_t) * (size_t)batch);
  double* values = malloc(sizeof(double) * (size_t)batch * (size_t)channels);
  if (t_ns == NULL || values == NULL) return 1;
  int64_t sent = 0, received = 0, batches = 0, n = 0;
  for (int more = 1; more;) {
    more = fgets(line, sizeof line, in) != NULL;
    if (more) {
      const int got = split(line, fields, MAX_COLUMNS);
      if (got != columns) {
        fprintf(stderr, "stream_recording: %s: a row has %d fields, the header %d\n", argv[3], got, columns);
        return 1;
      }
      t_ns[n] = strtoll(fields[0], NULL, 10);
      /* Odd batches are sent column-major, even ones row-major: both layouts must give detect's outputs. */
      for (int c = 0; c < channels; ++c) {
        const double v = strtod(fields[column_of[c]], NULL);
        if (batches % 2 == 1) {
          values[(int64_t)c * batch + n] = v; /* column-major with leading dimension `batch`: fixed below */
        } else {
          values[n * channels + c] = v;
        }
      }
      ++n;
    }
    if (n == batch || (!more && n > 0)) {
      int32_t layout = HOTFIRE_ROW_MAJOR;
      if (batches % 2 == 1) {
        layout = HOTFIRE_COLUMN_MAJOR;
        /* A short last batch: close the gaps so that channel c starts at c * n. */
        for (int c = 1; c < channels && n < batch; ++c) memmove(&values[(int64_t)c * n], &values[(int64_t)c * batch], sizeof(double) * (size_t)n);
      }
      for (;;) {
        s = hotfire_session_send(session, t_ns, n, values, channels, layout, NULL);
        if (s != HOTFIRE_RESOURCE_EXHAUSTED) break;
        if (drain_outputs(session, out, detectors, 100, &received) != 0) return 1; /* read, then send again */
      }
      if (s != HOTFIRE_OK) return fail("hotfire_session_send", s);
      sent += n;
      n = 0;
      ++batches;
      if (drain_outputs(session, out, detectors, 0, &received) != 0) return 1;
    }
  }
  fclose(in);

  hotfire_summary summary;
  s = hotfire_session_close(session, "stream_recording done", &summary);
  if (s != HOTFIRE_OK) return fail("hotfire_session_close", s);
  while (received < sent) {
    const int64_t before = received;
    if (drain_outputs(session, out, detectors, 5000, &received) != 0) return 1;
    if (received == before) {
      fprintf(stderr, "stream_recording: %" PRId64 " of %" PRId64 " samples' outputs after close\n", received, sent);
      return 1;
    }
  }
  fclose(out);

  FILE* events_out = fopen(argv[7], "w");
  if (events_out == NULL) return 1;
  hotfire_event events[64];
  int64_t count = 0;
  do {
    s = hotfire_session_read_events(session, events, 64, 0, &count);
    if (s != HOTFIRE_OK) return fail("hotfire_session_read_events", s);
    for (int64_t i = 0; i < count; ++i) {
      const hotfire_event* e = &events[i];
      fprintf(events_out, "%" PRIu64 " %d %s %s %" PRId64 " %" PRId64 " %" PRId64 "\n", e->id, (int)e->kind, e->detector_name,
              e->flag, e->start_ns, e->end_ns, e->t_ns);
    }
  } while (count > 0);
  fclose(events_out);

  printf("session %s\n", hotfire_session_id(session));
  printf("samples_processed %" PRId64 "\nsamples_rejected %" PRId64 "\nalarms_raised %" PRId64 "\nevents %" PRId64
         "\nevents_dropped %" PRId64 "\nbatches %" PRId64 "\nfirst_t_ns %" PRId64 "\nlast_t_ns %" PRId64 "\n",
         summary.samples_processed, summary.samples_rejected, summary.alarms_raised, summary.events,
         summary.events_dropped, batches, summary.first_t_ns, summary.last_t_ns);
  hotfire_session_free(session);
  hotfire_client_free(client);
  free(t_ns);
  free(values);
  return 0;
}
