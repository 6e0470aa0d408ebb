/* The bounded queue between the callers of msc_h5_append_* and a file's writer thread. A push blocks while
 * the queue holds max_count jobs or max_bytes of copied data (a single job larger than max_bytes is still
 * admitted into an empty queue); tickets let msc_h5_flush wait for everything queued before it. */
#include <stdlib.h>
#include <string.h>

#include "io/h5_internal.h"

int msc_wqueue_init(msc_wqueue *q, size_t max_count, size_t max_bytes) {
  memset(q, 0, sizeof *q);
  q->max_count = max_count ? max_count : 1;
  q->max_bytes = max_bytes;
  if (pthread_mutex_init(&q->mu, NULL)) return -1;
  if (pthread_cond_init(&q->changed, NULL)) {
    pthread_mutex_destroy(&q->mu);
    return -1;
  }
  return 0;
}

void msc_wqueue_destroy(msc_wqueue *q) {
  msc_job *j = q->head;
  while (j) {
    msc_job *next = j->next;
    msc_job_free(j);
    j = next;
  }
  q->head = q->tail = NULL;
  pthread_cond_destroy(&q->changed);
  pthread_mutex_destroy(&q->mu);
}

long msc_wqueue_push(msc_wqueue *q, msc_job *job) {
  pthread_mutex_lock(&q->mu);
  while (q->count > 0 && (q->count >= q->max_count || (q->max_bytes && q->bytes + job->bytes > q->max_bytes)))
    pthread_cond_wait(&q->changed, &q->mu);
  job->ticket = ++q->pushed;
  job->next = NULL;
  if (q->tail)
    q->tail->next = job;
  else
    q->head = job;
  q->tail = job;
  q->count++;
  q->bytes += job->bytes;
  long t = job->ticket;
  pthread_cond_broadcast(&q->changed);
  pthread_mutex_unlock(&q->mu);
  return t;
}

msc_job *msc_wqueue_pop(msc_wqueue *q) {
  pthread_mutex_lock(&q->mu);
  while (!q->head) pthread_cond_wait(&q->changed, &q->mu);
  msc_job *j = q->head;
  q->head = j->next;
  if (!q->head) q->tail = NULL;
  q->count--;
  q->bytes -= j->bytes;
  pthread_cond_broadcast(&q->changed);
  pthread_mutex_unlock(&q->mu);
  return j;
}

void msc_wqueue_complete(msc_wqueue *q, long ticket) {
  pthread_mutex_lock(&q->mu);
  if (ticket > q->completed) q->completed = ticket;
  pthread_cond_broadcast(&q->changed);
  pthread_mutex_unlock(&q->mu);
}

void msc_wqueue_wait(msc_wqueue *q, long ticket) {
  pthread_mutex_lock(&q->mu);
  while (q->completed < ticket) pthread_cond_wait(&q->changed, &q->mu);
  pthread_mutex_unlock(&q->mu);
}

void msc_wqueue_fail(msc_wqueue *q, const msc_error *err) {
  pthread_mutex_lock(&q->mu);
  if (!q->failed) {
    q->failed = true;
    q->error = *err;
  }
  pthread_mutex_unlock(&q->mu);
}

int msc_wqueue_status(msc_wqueue *q, msc_error *err) {
  pthread_mutex_lock(&q->mu);
  bool failed = q->failed;
  msc_error e = q->error;
  pthread_mutex_unlock(&q->mu);
  if (!failed) return 0;
  if (err) *err = e;
  return -1;
}

void msc_job_free(msc_job *job) {
  if (!job) return;
  free(job->data);
  free(job->clusters.data);
  free(job);
}
