/* A watcher of another DDS implementation (Cyclone DDS, Debian's cyclonedds-dev), for
 * the DDS Security tests (docs/security.md): a plain participant that reads the
 * built-in discovery topics for a while and counts the participants and the phevsim
 * endpoints (topic names "phevsim/...") it discovered. It needs no IDL: against a plain
 * farm it sees every writer and reader of it, against a secured one none (their
 * discovery is encrypted). Network: $CYCLONEDDS_URI (the test names the interface).
 *
 * usage: cyclone_watcher DOMAIN SECONDS
 * prints "cyclone: participants=N phevsim_writers=N phevsim_readers=N"; exit 0, or 1
 * when the participant cannot be made. */
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_SAMPLES 64
#define POLL_MS 100

static int is_phevsim_topic(const char* name) { return name != NULL && strncmp(name, "phevsim/", 8) == 0; }

/* Takes what `reader` holds; counts the endpoints of phevsim topics (or, for
 * participants, every sample) that are alive. */
static int take_count(dds_entity_t reader, int endpoints) {
  void* samples[MAX_SAMPLES] = {NULL};
  dds_sample_info_t infos[MAX_SAMPLES];
  int counted = 0;
  dds_return_t n;
  while ((n = dds_take(reader, samples, infos, MAX_SAMPLES, MAX_SAMPLES)) > 0) {
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      if (!endpoints) {
        ++counted;
      } else if (is_phevsim_topic(((dds_builtintopic_endpoint_t*)samples[i])->topic_name)) {
        ++counted;
      }
    }
    dds_return_loan(reader, samples, n);
  }
  return counted;
}

int main(int argc, char** argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: %s DOMAIN SECONDS\n", argv[0]);
    return 2;
  }
  const dds_domainid_t domain = (dds_domainid_t)atoi(argv[1]);
  const double seconds = atof(argv[2]);
  const dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "cyclone: cannot create a participant: %s\n", dds_strretcode(-participant));
    return 1;
  }
  const dds_entity_t participants = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, NULL, NULL);
  const dds_entity_t writers = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, NULL, NULL);
  const dds_entity_t readers = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, NULL, NULL);
  if (participants < 0 || writers < 0 || readers < 0) {
    fprintf(stderr, "cyclone: cannot create the built-in readers\n");
    return 1;
  }
  fprintf(stderr, "cyclone: ready\n");
  int seen_participants = 0, seen_writers = 0, seen_readers = 0;
  const int polls = (int)(seconds * 1000 / POLL_MS);
  for (int i = 0; i < polls; ++i) {
    dds_sleepfor(DDS_MSECS(POLL_MS));
    seen_participants += take_count(participants, 0);
    seen_writers += take_count(writers, 1);
    seen_readers += take_count(readers, 1);
  }
  /* Our own participant is one of them. */
  fprintf(stderr, "cyclone: participants=%d phevsim_writers=%d phevsim_readers=%d\n", seen_participants - 1,
          seen_writers, seen_readers);
  dds_delete(participant);
  return 0;
}
