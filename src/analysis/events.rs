//! Events of the main drop from its time series (docs/analysis.md): first
//! contact, first maximum spread, lift-off, apex, second contact and second
//! maximum spread. Pure: samples in, events out.

/// The main drop at one snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub time: f64,
    /// Its lowest particle's height above the wall top.
    pub bottom: f64,
    pub spread: f64,
    /// Its centre of mass's height above the wall top.
    pub com_height: f64,
}

/// A value at a time (absolute, the run's reduced time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    pub time: f64,
    pub value: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Events {
    pub first_contact: Option<f64>,
    pub max_spread: Option<Event>,
    pub lift_off: Option<f64>,
    /// The highest bottom between lift-off and the second contact.
    pub apex: Option<Event>,
    /// The highest centre of mass in the same interval.
    pub apex_com: Option<Event>,
    pub second_contact: Option<f64>,
    pub second_max_spread: Option<Event>,
}

/// A spread maximum the drop recoils from by this fraction counts.
pub const RECOIL: f64 = 0.05;

/// A departure from the wall is a lift-off only when the drop stays off for
/// this many snapshots in a row (or to the end of the run): a bottom that
/// flickers past the wall's range for a snapshot or two while the drop is
/// still recoiling on the wall is not a flight (the 170 deg impact of
/// docs/validation.md did so for 0.4 ms before it left).
pub const MIN_FLIGHT_SAMPLES: usize = 3;

/// The first spread maximum in `start..end` that a recoil follows: the first
/// sample that is the largest so far and after which the spread falls below
/// (1 - RECOIL) of it before exceeding it; the largest when none does.
fn first_maximum(s: &[Sample], start: usize, end: usize) -> usize {
    let mut best = start;
    for k in start..end {
        if s[k].spread > s[best].spread {
            best = k;
        }
        if s[k].spread < (1.0 - RECOIL) * s[best].spread {
            return best;
        }
    }
    best
}

/// The time the bottom crosses `range` between samples k - 1 and k
/// (linear in the bottom height); sample k's time when k is the first.
fn crossing(s: &[Sample], k: usize, range: f64) -> f64 {
    if k == 0 {
        return s[0].time;
    }
    let (a, b) = (&s[k - 1], &s[k]);
    let span = a.bottom - b.bottom;
    let f = if span != 0.0 {
        ((a.bottom - range) / span).clamp(0.0, 1.0)
    } else {
        1.0
    };
    a.time + f * (b.time - a.time)
}

/// The events, for a wall felt within `range` of its top.
pub fn events(s: &[Sample], range: f64) -> Events {
    let touching = |k: usize| s[k].bottom < range;
    let next = |from: usize, want: bool| (from..s.len()).find(|&k| touching(k) == want);
    // The first sample from `from` that starts a flight of MIN_FLIGHT_SAMPLES.
    let flight_from =
        |from: usize| (from..s.len()).find(|&k| (k..(k + MIN_FLIGHT_SAMPLES).min(s.len())).all(|j| !touching(j)));
    let mut ev = Events::default();
    let Some(contact) = next(0, true) else { return ev };
    ev.first_contact = Some(crossing(s, contact, range));
    let leave = flight_from(contact).unwrap_or(s.len());
    let at_max = first_maximum(s, contact, leave);
    ev.max_spread = Some(Event {
        time: s[at_max].time,
        value: s[at_max].spread,
    });
    if leave == s.len() {
        return ev;
    }
    ev.lift_off = Some(crossing(s, leave, range));
    let back = next(leave, true);
    let flight = leave..back.unwrap_or(s.len());
    let highest = |height: fn(&Sample) -> f64| {
        let k = flight
            .clone()
            .fold(flight.start, |b, k| if height(&s[k]) > height(&s[b]) { k } else { b });
        // An apex only when the drop falls after it.
        let falls = flight
            .clone()
            .skip_while(|&j| j <= k)
            .any(|j| height(&s[j]) < height(&s[k]));
        falls.then(|| Event {
            time: s[k].time,
            value: height(&s[k]),
        })
    };
    ev.apex = highest(|x| x.bottom);
    ev.apex_com = highest(|x| x.com_height);
    let Some(back) = back else { return ev };
    ev.second_contact = Some(crossing(s, back, range));
    let leave_again = flight_from(back).unwrap_or(s.len());
    let at_second = first_maximum(s, back, leave_again);
    ev.second_max_spread = Some(Event {
        time: s[at_second].time,
        value: s[at_second].spread,
    });
    ev
}
