/* faultnet: a user-space fault injector for the UDP traffic of one process.
 *
 * LD_PRELOAD=target/faultnet/libfaultnet.so PROGRAM wraps the libc calls that send
 * and receive datagrams (sendto, sendmsg, sendmmsg, send, recvfrom, recvmsg, recv) on
 * IPv4/IPv6 datagram sockets; other sockets pass through untouched. Per datagram, with
 * a seeded generator:
 *   FAULTNET_SEND_LOSS     probability that a sent datagram is dropped      (0..1)
 *   FAULTNET_SEND_DUP      probability that it goes out twice               (0..1)
 *   FAULTNET_SEND_REORDER  probability that it is held back and sent after the next
 *                          datagram (or after 50 ms, whichever comes first)   (0..1)
 *   FAULTNET_RECV_LOSS     probability that a received datagram is discarded (0..1)
 *   FAULTNET_SEED          seed of the generator (default 1)
 *   FAULTNET_CTL           a control file, read at most every 5 ms: while its first
 *                          byte is '1', nothing is sent or received (a blackout)
 *   FAULTNET_STATS         a file rewritten about once a second and at exit with the
 *                          counts: "sent N dropped N dup N reordered N recv N recv_dropped N"
 * The kernel here has no netem, iptables or nft; tests/test_faults.py and
 * tests/bench_faults.py use this instead. Build: tests/faultnet/build.sh.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

typedef ssize_t (*sendto_fn)(int, const void *, size_t, int, const struct sockaddr *, socklen_t);
typedef ssize_t (*sendmsg_fn)(int, const struct msghdr *, int);
typedef int (*sendmmsg_fn)(int, struct mmsghdr *, unsigned int, int);
typedef ssize_t (*send_fn)(int, const void *, size_t, int);
typedef ssize_t (*recvfrom_fn)(int, void *, size_t, int, struct sockaddr *, socklen_t *);
typedef ssize_t (*recvmsg_fn)(int, struct msghdr *, int);
typedef ssize_t (*recv_fn)(int, void *, size_t, int);

static sendto_fn real_sendto;
static sendmsg_fn real_sendmsg;
static sendmmsg_fn real_sendmmsg;
static send_fn real_send;
static recvfrom_fn real_recvfrom;
static recvmsg_fn real_recvmsg;
static recv_fn real_recv;

static double send_loss, send_dup, send_reorder, recv_loss;
static const char *ctl_path, *stats_path;
static uint64_t rng_state = 1;
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_once_t once = PTHREAD_ONCE_INIT;

static unsigned long long n_sent, n_dropped, n_dup, n_reordered, n_recv, n_recv_dropped;
static int blackout;
static double ctl_checked_at, stats_written_at;

/* One held-back datagram (reorder), re-sent with sendto. */
static struct {
  int active;
  int fd;
  int flags;
  struct sockaddr_storage addr;
  socklen_t addrlen;
  size_t len;
  double since;
  unsigned char buf[65536];
} held;

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static double env_prob(const char *name) {
  const char *v = getenv(name);
  if (!v || !*v) return 0.0;
  double p = atof(v);
  return p < 0 ? 0 : (p > 1 ? 1 : p);
}

static void init(void) {
  real_sendto = (sendto_fn)dlsym(RTLD_NEXT, "sendto");
  real_sendmsg = (sendmsg_fn)dlsym(RTLD_NEXT, "sendmsg");
  real_sendmmsg = (sendmmsg_fn)dlsym(RTLD_NEXT, "sendmmsg");
  real_send = (send_fn)dlsym(RTLD_NEXT, "send");
  real_recvfrom = (recvfrom_fn)dlsym(RTLD_NEXT, "recvfrom");
  real_recvmsg = (recvmsg_fn)dlsym(RTLD_NEXT, "recvmsg");
  real_recv = (recv_fn)dlsym(RTLD_NEXT, "recv");
  send_loss = env_prob("FAULTNET_SEND_LOSS");
  send_dup = env_prob("FAULTNET_SEND_DUP");
  send_reorder = env_prob("FAULTNET_SEND_REORDER");
  recv_loss = env_prob("FAULTNET_RECV_LOSS");
  const char *seed = getenv("FAULTNET_SEED");
  rng_state = seed && *seed ? strtoull(seed, NULL, 10) : 1;
  rng_state = rng_state * 0x9E3779B97F4A7C15ull + 0x2545F4914F6CDD1Dull;
  if (!rng_state) rng_state = 1;
  ctl_path = getenv("FAULTNET_CTL");
  stats_path = getenv("FAULTNET_STATS");
}

static void ensure_init(void) { pthread_once(&once, init); }

/* xorshift64*: uniform in [0, 1). Called with `lock` held. */
static double rnd(void) {
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return (double)((rng_state * 0x2545F4914F6CDD1Dull) >> 11) / 9007199254740992.0;
}

static int is_inet_dgram(int fd) {
  int type = 0, domain = 0;
  socklen_t l = sizeof type;
  if (getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &l) != 0 || type != SOCK_DGRAM) return 0;
  l = sizeof domain;
  if (getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &l) != 0) return 0;
  return domain == AF_INET || domain == AF_INET6;
}

static void write_stats_locked(void) {
  if (!stats_path) return;
  char tmp[4096];
  snprintf(tmp, sizeof tmp, "%s.%d.tmp", stats_path, (int)getpid());
  int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return;
  char line[256];
  int n = snprintf(line, sizeof line,
                   "sent %llu dropped %llu dup %llu reordered %llu recv %llu recv_dropped %llu\n",
                   n_sent, n_dropped, n_dup, n_reordered, n_recv, n_recv_dropped);
  if (write(fd, line, n) == n) {
    close(fd);
    rename(tmp, stats_path);
  } else {
    close(fd);
    unlink(tmp);
  }
}

/* Called with `lock` held: the blackout flag from the control file, the stats file. */
static void housekeeping_locked(void) {
  double t = now_s();
  if (ctl_path && t - ctl_checked_at > 0.005) {
    ctl_checked_at = t;
    int fd = open(ctl_path, O_RDONLY);
    char c = '0';
    if (fd >= 0) {
      if (read(fd, &c, 1) != 1) c = '0';
      close(fd);
    }
    blackout = c == '1';
  }
  if (stats_path && t - stats_written_at > 1.0) {
    stats_written_at = t;
    write_stats_locked();
  }
}

static void flush_held_locked(int force) {
  if (!held.active) return;
  if (!force && now_s() - held.since < 0.05) return;
  held.active = 0;
  if (!blackout)
    real_sendto(held.fd, held.buf, held.len, held.flags,
                held.addrlen ? (struct sockaddr *)&held.addr : NULL, held.addrlen);
}

__attribute__((destructor)) static void at_exit(void) {
  if (!real_sendto) return;
  pthread_mutex_lock(&lock);
  flush_held_locked(1);
  write_stats_locked();
  pthread_mutex_unlock(&lock);
}

enum verdict { PASS, DROP, DUP, HOLD };

/* What happens to one outgoing datagram. */
static enum verdict send_verdict(void) {
  n_sent++;
  if (blackout || rnd() < send_loss) {
    n_dropped++;
    return DROP;
  }
  if (rnd() < send_dup) {
    n_dup++;
    return DUP;
  }
  if (!held.active && rnd() < send_reorder) {
    n_reordered++;
    return HOLD;
  }
  return PASS;
}

/* Copies a datagram (gathered from iov) into the held slot. */
static void hold(int fd, const struct iovec *iov, size_t iovlen, int flags, const void *addr,
                 socklen_t addrlen) {
  size_t len = 0;
  for (size_t i = 0; i < iovlen && len < sizeof held.buf; i++) {
    size_t n = iov[i].iov_len;
    if (n > sizeof held.buf - len) n = sizeof held.buf - len;
    memcpy(held.buf + len, iov[i].iov_base, n);
    len += n;
  }
  held.active = 1;
  held.fd = fd;
  held.flags = flags;
  held.len = len;
  held.addrlen = addr && addrlen <= sizeof held.addr ? addrlen : 0;
  if (held.addrlen) memcpy(&held.addr, addr, held.addrlen);
  held.since = now_s();
}

static ssize_t total_len(const struct iovec *iov, size_t n) {
  ssize_t t = 0;
  for (size_t i = 0; i < n; i++) t += iov[i].iov_len;
  return t;
}

ssize_t sendto(int fd, const void *buf, size_t len, int flags, const struct sockaddr *addr,
               socklen_t addrlen) {
  ensure_init();
  if (!is_inet_dgram(fd)) return real_sendto(fd, buf, len, flags, addr, addrlen);
  pthread_mutex_lock(&lock);
  housekeeping_locked();
  enum verdict v = send_verdict();
  ssize_t r = (ssize_t)len;
  if (v == HOLD) {
    struct iovec iov = {(void *)buf, len};
    hold(fd, &iov, 1, flags, addr, addrlen);
  } else if (v != DROP) {
    r = real_sendto(fd, buf, len, flags, addr, addrlen);
    if (v == DUP && r >= 0) real_sendto(fd, buf, len, flags, addr, addrlen);
    flush_held_locked(1);
  }
  pthread_mutex_unlock(&lock);
  return r;
}

ssize_t send(int fd, const void *buf, size_t len, int flags) {
  ensure_init();
  if (!is_inet_dgram(fd)) return real_send(fd, buf, len, flags);
  return sendto(fd, buf, len, flags, NULL, 0);
}

ssize_t sendmsg(int fd, const struct msghdr *msg, int flags) {
  ensure_init();
  if (!is_inet_dgram(fd)) return real_sendmsg(fd, msg, flags);
  pthread_mutex_lock(&lock);
  housekeeping_locked();
  enum verdict v = send_verdict();
  ssize_t r = total_len(msg->msg_iov, msg->msg_iovlen);
  if (v == HOLD) {
    hold(fd, msg->msg_iov, msg->msg_iovlen, flags, msg->msg_name, msg->msg_namelen);
  } else if (v != DROP) {
    r = real_sendmsg(fd, msg, flags);
    if (v == DUP && r >= 0) real_sendmsg(fd, msg, flags);
    flush_held_locked(1);
  }
  pthread_mutex_unlock(&lock);
  return r;
}

int sendmmsg(int fd, struct mmsghdr *msgs, unsigned int vlen, int flags) {
  ensure_init();
  if (!is_inet_dgram(fd)) return real_sendmmsg(fd, msgs, vlen, flags);
  unsigned int i;
  for (i = 0; i < vlen; i++) {
    ssize_t r = sendmsg(fd, &msgs[i].msg_hdr, flags);
    if (r < 0) return i ? (int)i : -1;
    msgs[i].msg_len = (unsigned int)r;
  }
  return (int)i;
}

/* Whether a datagram just received is discarded (counted). */
static int recv_discard(int fd, int flags) {
  if (flags & MSG_PEEK) return 0;
  pthread_mutex_lock(&lock);
  housekeeping_locked();
  flush_held_locked(0);
  n_recv++;
  int drop = blackout || rnd() < recv_loss;
  if (drop) n_recv_dropped++;
  pthread_mutex_unlock(&lock);
  (void)fd;
  return drop;
}

/* Whether a read that found nothing more queued after a discard would have blocked. */
static int is_blocking(int fd, int flags) {
  return !(flags & MSG_DONTWAIT) && !(fcntl(fd, F_GETFL) & O_NONBLOCK);
}

/* After a discarded datagram the call reads the next one if it is already queued.
 * Otherwise a non-blocking read returns EAGAIN, as the kernel would, and a blocking one
 * returns an empty datagram (which RTPS stacks ignore) instead of waiting: a receiver
 * that polls several blocking sockets from one thread (Cyclone DDS) must not wait on
 * this one for the next datagram while the others fill up, which a lost datagram on a
 * real network never makes it do. */
static ssize_t after_discard(ssize_t r, int blocking) {
  if (r < 0 && blocking && (errno == EAGAIN || errno == EWOULDBLOCK)) return 0;
  return r;
}

ssize_t recvfrom(int fd, void *buf, size_t len, int flags, struct sockaddr *addr,
                 socklen_t *addrlen) {
  ensure_init();
  if (!is_inet_dgram(fd)) return real_recvfrom(fd, buf, len, flags, addr, addrlen);
  socklen_t cap = addrlen ? *addrlen : 0;
  int blocking = is_blocking(fd, flags), discarded = 0;
  for (;;) {
    if (addrlen) *addrlen = cap;
    ssize_t r = real_recvfrom(fd, buf, len, discarded ? flags | MSG_DONTWAIT : flags, addr, addrlen);
    if (r < 0) return discarded ? after_discard(r, blocking) : r;
    if (!recv_discard(fd, flags)) return r;
    discarded = 1;
  }
}

ssize_t recv(int fd, void *buf, size_t len, int flags) {
  ensure_init();
  if (!is_inet_dgram(fd)) return real_recv(fd, buf, len, flags);
  return recvfrom(fd, buf, len, flags, NULL, NULL);
}

ssize_t recvmsg(int fd, struct msghdr *msg, int flags) {
  ensure_init();
  if (!is_inet_dgram(fd)) return real_recvmsg(fd, msg, flags);
  socklen_t namelen = msg->msg_namelen;
  size_t controllen = msg->msg_controllen;
  int blocking = is_blocking(fd, flags), discarded = 0;
  for (;;) {
    msg->msg_namelen = namelen;
    msg->msg_controllen = controllen;
    ssize_t r = real_recvmsg(fd, msg, discarded ? flags | MSG_DONTWAIT : flags);
    if (r < 0) {
      if (!discarded) return r;
      r = after_discard(r, blocking);
      if (r == 0) {
        msg->msg_namelen = 0;
        msg->msg_controllen = 0;
        msg->msg_flags = 0;
      }
      return r;
    }
    if (!recv_discard(fd, flags)) return r;
    discarded = 1;
  }
}
