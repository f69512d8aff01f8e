/* A watcher of another DDS implementation (Cyclone DDS, Debian's cyclonedds-dev), for
 * the DDS Security tests (docs/security.md): a plain participant that reads the
 * built-in discovery topics for a while and counts the participants and the phevsim
 * endpoints (topic names "phevsim/...") it discovered. It needs no IDL: against a plain
 * farm it sees every writer and reader of it, against a secured one none (their
 * discovery is encrypted; their participant announcements are not, by the DDS Security
 * standard, so it counts the phevsim participants too). Endpoints count only when their
 * participant is a phevsim one (named "phevsim-..."): a foreign test program watching
 * beside it has endpoints of the same topics. Network: $CYCLONEDDS_URI.
 *
 * usage: cyclone_watcher DOMAIN SECONDS   (or until SIGTERM / SIGINT)
 * prints "cyclone: phevsim_participants=N phevsim_writers=N phevsim_readers=N"; exit 0, or 1
 * when the participant cannot be made. */
#include <dds/dds.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_SAMPLES 64
#define POLL_MS 100

static volatile sig_atomic_t g_stop = 0;
static void on_stop(int signal_number) {
  (void)signal_number;
  g_stop = 1;
}

static int is_phevsim(const char* name) { return name != NULL && strncmp(name, "phevsim", 7) == 0; }

/* What was discovered: the keys of the phevsim participants (named "phevsim-...") and
 * of the participant of each endpoint of a phevsim topic. */
#define MAX_SEEN 4096
struct Seen {
  dds_guid_t participants[MAX_SEEN];
  int n_participants;
  dds_guid_t writer_owners[MAX_SEEN];
  int n_writers;
  dds_guid_t reader_owners[MAX_SEEN];
  int n_readers;
};

static void take_participants(dds_entity_t reader, struct Seen* seen) {
  void* samples[MAX_SAMPLES] = {NULL};
  dds_sample_info_t infos[MAX_SAMPLES];
  dds_return_t n;
  while ((n = dds_take(reader, samples, infos, MAX_SAMPLES, MAX_SAMPLES)) > 0) {
    for (int i = 0; i < n; ++i) {
      const dds_builtintopic_participant_t* p = samples[i];
      char* name = NULL;
      if (infos[i].valid_data && dds_qget_entity_name(p->qos, &name) && is_phevsim(name) &&
          seen->n_participants < MAX_SEEN) {
        seen->participants[seen->n_participants++] = p->key;
      }
      dds_free(name);
    }
    dds_return_loan(reader, samples, n);
  }
}

static void take_endpoints(dds_entity_t reader, dds_guid_t* owners, int* count) {
  void* samples[MAX_SAMPLES] = {NULL};
  dds_sample_info_t infos[MAX_SAMPLES];
  dds_return_t n;
  while ((n = dds_take(reader, samples, infos, MAX_SAMPLES, MAX_SAMPLES)) > 0) {
    for (int i = 0; i < n; ++i) {
      const dds_builtintopic_endpoint_t* e = samples[i];
      if (infos[i].valid_data && is_phevsim(e->topic_name) && *count < MAX_SEEN) owners[(*count)++] = e->participant_key;
    }
    dds_return_loan(reader, samples, n);
  }
}

/* Endpoints whose participant is a phevsim one (not, say, a foreign test program). */
static int owned_by_phevsim(const struct Seen* seen, const dds_guid_t* owners, int count) {
  int out = 0;
  for (int i = 0; i < count; ++i) {
    for (int j = 0; j < seen->n_participants; ++j) {
      if (memcmp(owners[i].v, seen->participants[j].v, sizeof owners[i].v) == 0) {
        ++out;
        break;
      }
    }
  }
  return out;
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
  static struct Seen seen;
  const int polls = (int)(seconds * 1000 / POLL_MS);
  signal(SIGTERM, on_stop);
  signal(SIGINT, on_stop);
  for (int i = 0; i < polls && !g_stop; ++i) {
    dds_sleepfor(DDS_MSECS(POLL_MS));
    take_participants(participants, &seen);
    take_endpoints(writers, seen.writer_owners, &seen.n_writers);
    take_endpoints(readers, seen.reader_owners, &seen.n_readers);
  }
  fprintf(stderr, "cyclone: phevsim_participants=%d phevsim_writers=%d phevsim_readers=%d\n", seen.n_participants,
          owned_by_phevsim(&seen, seen.writer_owners, seen.n_writers),
          owned_by_phevsim(&seen, seen.reader_owners, seen.n_readers));
  dds_delete(participant);
  return 0;
}
