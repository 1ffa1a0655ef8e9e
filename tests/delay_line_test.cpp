#include "imavm/teleop/delay_line.hpp"

#include "imavm/teleop/channel.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

TEST(DelayLine, ConstantDelayShiftsTheSignal) {
  DelayLine<double> line(1000);
  const double dt = 1e-3, T = 0.05;
  for (int k = 0; k < 500; ++k) {
    const double t = k * dt;
    line.push(t, std::sin(t));
    double stamp = 0;
    const double y = line.read(t, T, &stamp);
    if (t >= T) {
      EXPECT_NEAR(stamp, t - T, 1e-9);
      EXPECT_NEAR(y, std::sin(t - T), 1e-9);
    } else {
      EXPECT_EQ(y, 0.0);  // initial value before the first sample aged enough
    }
  }
}

TEST(DelayLine, TimeVaryingDelayNeverRunsBackwards) {
  DelayLine<double> line(2000);
  const double dt = 1e-3;
  double last_stamp = -1e9;
  for (int k = 0; k < 1500; ++k) {
    const double t = k * dt;
    line.push(t, t);
    // delay swings 0.3 s -> 0 s in 0.1 s: dT/dt = -3 < -1 would make t - T(t) run backwards
    const double T = 0.15 + 0.15 * std::cos(2 * kPi * t / 0.2);
    double stamp = 0;
    const double y = line.read(t, T, &stamp);
    if (k > 400) {
      EXPECT_GE(stamp, last_stamp);
      EXPECT_EQ(y, stamp);
      // either the newest sample old enough, or (delay shrinking too fast) the last output held
      EXPECT_TRUE(stamp <= t - T + 1e-12 || stamp == last_stamp) << "t=" << t << " T=" << T;
    }
    last_stamp = stamp;
  }
}

TEST(DelayLine, KeepsOnlyCapacitySamples) {
  DelayLine<int> line(10, -1);
  for (int k = 0; k < 100; ++k) line.push(k * 1.0, k);
  EXPECT_EQ(line.size(), 10u);
  EXPECT_EQ(line.read(99.0, 5.0), 94);
  // older than the buffer holds: the oldest available, never an invented value
  DelayLine<int> line2(10, -1);
  for (int k = 0; k < 100; ++k) line2.push(k * 1.0, k);
  EXPECT_EQ(line2.read(99.0, 50.0), -1);
  EXPECT_FALSE(line2.push(50.0, 7));  // stamps must not go back
}

TEST(DelayLine, RejectsTinyCapacity) { EXPECT_THROW(DelayLine<double>(1), Error); }

// Eq. (12) over a Channel: every sample received was sent at or before t - T(t) with T(t) the
// law's delay; with no loss it is the newest such sample; the share lost is the configured one
// (within 4 sigma of the binomial); nothing arrives before the first delay has passed.
TEST(Channel, DeliversByTheDelayLawAndLosesTheConfiguredShare) {
  for (double loss : {0.0, 0.3}) {
    ChannelParams<double> p;
    p.delay = 0.1;
    p.amplitude = 0.04;
    p.period = 2.0;
    p.loss = loss;
    const double dt = 1e-3;
    Channel<double> ch(p, dt, 42);
    int sent = 0, offered = 0;
    for (int k = 0; k < 20000; ++k) {
      const double t = k * dt;
      ++offered;
      sent += ch.send(t, t) ? 1 : 0;
      const double v = ch.receive(t);
      const double T = p.delay_at(t, 0.0);  // no jitter: the law itself
      if (t < p.delay - p.amplitude - 1e-9) {
        EXPECT_FALSE(ch.has_sample()) << t;
        continue;
      }
      if (!ch.has_sample()) continue;
      EXPECT_EQ(v, ch.stamp());
      EXPECT_LE(ch.stamp(), t - T + 1e-9) << t;
      // without loss it is the newest sample due: |dT/dt| = 2 pi A / P < 1, so the line never
      // has to hold an older one
      if (loss == 0.0) {
        EXPECT_GT(ch.stamp(), t - T - dt - 1e-9) << t;
      }
    }
    const double share = 1.0 - double(sent) / offered;
    EXPECT_NEAR(share, loss, 4.0 * std::sqrt(loss * (1 - loss) / offered) + 1e-12);
  }
  // fresh(): a receiver that takes in each sample once, when it arrives, sees every distinct value
  // the channel delivered once (values are their send times, so distinct values count deliveries)
  {
    ChannelParams<double> p;
    p.delay = 0.08;
    p.jitter = 0.01;
    p.loss = 0.2;
    Channel<double> ch(p, 0.05, 7);
    int fresh = 0, distinct = 0;
    double last = -1;
    for (int k = 0; k < 20000; ++k) {
      const double t = k * 1e-3;
      if (k % 50 == 0) ch.send(t, t);  // a control-rate sender
      const double v = ch.receive(t);
      if (ch.fresh()) ++fresh;
      if (ch.has_sample() && v != last) {
        ++distinct;
        last = v;
      }
      if (!ch.has_sample()) {
        EXPECT_FALSE(ch.fresh());
      }
    }
    EXPECT_EQ(fresh, distinct);
    EXPECT_GT(fresh, 250);  // about 0.8 of the 400 samples sent
  }
  ChannelParams<double> bad;
  bad.amplitude = 0.1;  // more than the delay: T(t) would go negative
  EXPECT_THROW(bad.validate(), Error);
}

}  // namespace
}  // namespace imavm::test
