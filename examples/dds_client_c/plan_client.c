/* A C client of the StaMo planning service that uses only the types idlc
 * generates from idl/plan.idl and the Cyclone DDS C API, as a robot program
 * written in C (or a port to another DDS vendor) would.
 *
 *   dds_client_c MODEL START.png GOAL.png [DOMAIN]
 *
 * Protocol (idl/plan.idl, docs/service.md): write a stamo_msg_PlanRequest on
 * "rq/stamo/planRequest" (default partition) with a header {guid, seq}; the
 * service writes one stamo_msg_PlanReply with the same header on
 * "rr/stamo/planReply", only in the partition "stamo.reply.<guid as 16
 * lowercase hex digits>": the reply reader's subscriber must be in that
 * partition (a reader without it receives nothing). QoS on both topics:
 * reliable, volatile, keep-last 64. Wait until both the writer and the reader
 * are matched (the service creates the writer for this client's partition
 * when it discovers the reader), and re-send the request (same header, same
 * content) until a reply arrives: the service plans a repeated header once
 * and re-sends its reply; the same header with other content is refused.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dds/dds.h"
#include "plan.h"

static unsigned char* read_file(const char* path, uint32_t* len) {
  FILE* f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  unsigned char* buf = n > 0 ? malloc((size_t)n) : NULL;
  if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
    free(buf);
    buf = NULL;
  }
  fclose(f);
  *len = (uint32_t)n;
  return buf;
}

static void set_image(stamo_msg_Image* img, unsigned char* bytes, uint32_t len) {
  img->format = stamo_msg_IMAGE_ENCODED;
  img->width = img->height = 0;
  img->data._buffer = bytes;
  img->data._length = img->data._maximum = len;
  img->data._release = false;
}

int main(int argc, char** argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s MODEL START.png GOAL.png [DOMAIN]\n", argv[0]);
    return 2;
  }
  const dds_domainid_t domain = argc > 4 ? (dds_domainid_t)atoi(argv[4]) : DDS_DOMAIN_DEFAULT;
  uint32_t start_len = 0, goal_len = 0;
  unsigned char* start = read_file(argv[2], &start_len);
  unsigned char* goal = read_file(argv[3], &goal_len);
  if (!start || !goal) {
    fprintf(stderr, "cannot read %s\n", start ? argv[3] : argv[2]);
    return 2;
  }

  dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(participant));
    return 1;
  }
  dds_entity_t rq = dds_create_topic(participant, &stamo_msg_PlanRequest_desc, "rq/stamo/planRequest", NULL, NULL);
  dds_entity_t rr = dds_create_topic(participant, &stamo_msg_PlanReply_desc, "rr/stamo/planReply", NULL, NULL);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 64);
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_entity_t writer = dds_create_writer(participant, rq, qos, NULL);

  /* This client's identity (not 0), and its reply partition. */
  uint64_t guid = 0;
  while (guid == 0) guid = ((uint64_t)time(NULL) << 20) ^ ((uint64_t)rand() << 8) ^ (uint64_t)(uintptr_t)&guid;
  char partition[40];
  snprintf(partition, sizeof partition, "stamo.reply.%016llx", (unsigned long long)guid);
  dds_qos_t* sqos = dds_create_qos();
  dds_qset_partition1(sqos, partition);
  dds_entity_t subscriber = dds_create_subscriber(participant, sqos, NULL);
  dds_delete_qos(sqos);
  dds_entity_t reader = dds_create_reader(subscriber, rr, qos, NULL);
  dds_delete_qos(qos);

  /* Wait (up to 10 s) until a service matches both topics. */
  dds_publication_matched_status_t pm;
  dds_subscription_matched_status_t sm;
  int matched = 0;
  for (int i = 0; i < 1000 && !matched; ++i) {
    dds_get_publication_matched_status(writer, &pm);
    dds_get_subscription_matched_status(reader, &sm);
    matched = pm.current_count > 0 && sm.current_count > 0;
    if (!matched) dds_sleepfor(DDS_MSECS(10));
  }
  if (!matched) {
    fprintf(stderr, "no planning service on this domain\n");
    dds_delete(participant);
    return 1;
  }

  stamo_msg_PlanRequest req;
  memset(&req, 0, sizeof req);
  req.header.guid = guid;
  req.header.seq = 1;
  req.model = argv[1];
  set_image(&req.start, start, start_len);
  set_image(&req.goal, goal, goal_len);
  req.start_latent.values._release = req.goal_latent.values._release = false;
  req.options.refine = true;
  req.options.head = "";   /* "" = the bundle's default (also for planner and search) */
  req.options.search = "";
  req.options.planner = "rrtconnect";
  req.options.max_waypoints = 8;
  req.options.min_waypoints = 1;
  req.options.deadline_ms = 0; /* 0 = the service's maximum planning time */
  req.options.seed = 1;
  req.options.return_waypoints = false;

  int rc = 1, answered = 0;
  for (int attempt = 0; attempt < 100 && !answered; ++attempt) {
    dds_write(writer, &req); /* the same header every time */
    for (int poll = 0; poll < 20 && !answered; ++poll) {
      void* samples[8] = {NULL};
      dds_sample_info_t infos[8];
      int n = dds_take(reader, samples, infos, 8, 8);
      for (int i = 0; i < n; ++i) {
        const stamo_msg_PlanReply* r = samples[i];
        if (!infos[i].valid_data || r->header.guid != req.header.guid || r->header.seq != req.header.seq) continue;
        answered = 1;
        printf("status %d %s\n", (int)r->status, r->message);
        if (r->status == stamo_msg_STATUS_OK) {
          printf("%u actions x %u (chunk %u), confidence %.3f, model %s\n", r->rows, r->cols, r->chunk,
                 r->confidence, r->model_hash);
          for (uint32_t a = 0; a < r->rows; ++a) {
            for (uint32_t b = 0; b < r->cols; ++b) printf("%s% .5f", b ? " " : "", r->actions._buffer[a * r->cols + b]);
            printf("\n");
          }
          rc = 0;
        } else {
          rc = r->status == stamo_msg_STATUS_INVALID_REQUEST ? 2 : 1;
        }
      }
      if (n > 0) dds_return_loan(reader, samples, n);
      if (!answered) dds_sleepfor(DDS_MSECS(5));
    }
  }
  if (!answered) fprintf(stderr, "no reply\n");
  dds_delete(participant);
  free(start);
  free(goal);
  return rc;
}
