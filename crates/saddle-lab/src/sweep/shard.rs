//! Deterministic parts of a sweep for cluster schedulers (SLURM job arrays, Kubernetes
//! indexed Jobs): shard `I/N` holds the runs whose index is `I` modulo `N`.
//!
//! Round-robin rather than contiguous blocks: neighbouring runs of a grid differ in the
//! fastest parameter only and often cost about the same, so striding spreads slow corners of
//! the grid over every shard.

use std::fmt;
use std::str::FromStr;

/// Shard `index` of `count` (0-based, as `SLURM_ARRAY_TASK_ID` with `--array=0-(N-1)` and
/// Kubernetes' `JOB_COMPLETION_INDEX`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which part, `0 <= index < count`.
    pub index: usize,
    /// How many parts.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether run `run_index` belongs to this shard.
    pub fn contains(&self, run_index: usize) -> bool {
        run_index % self.count == self.index
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Why a text is not a shard `I/N`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// No `/`.
    #[error("`{0}` is not of the form I/N (e.g. 0/4)")]
    NotIOverN(String),
    /// `I` is not an integer `>= 0`.
    #[error("shard index `{0}` is not a non-negative integer")]
    BadIndex(String),
    /// `N` is not an integer.
    #[error("shard count `{0}` is not a positive integer")]
    BadCount(String),
    /// `N = 0`.
    #[error("shard count must be positive")]
    ZeroCount,
    /// `I >= N`.
    #[error("shard index {index} must be below the count {count} (indices are 0-based)")]
    IndexNotBelowCount {
        /// `I`.
        index: usize,
        /// `N`.
        count: usize,
    },
}

/// A shard is written `"I/N"` in `sweep.json`.
impl serde::Serialize for Shard {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Shard {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

impl FromStr for Shard {
    type Err = ShardError;

    /// Parses `I/N` with `0 <= I < N`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| ShardError::NotIOverN(s.into()))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| ShardError::BadIndex(i.into()))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| ShardError::BadCount(n.into()))?;
        if count == 0 {
            return Err(ShardError::ZeroCount);
        }
        if index >= count {
            return Err(ShardError::IndexNotBelowCount { index, count });
        }
        Ok(Shard { index, count })
    }
}

/// `--shard` as given: the whole shard `I/N`, only the count `N` (the index from the
/// scheduler), or `auto` (both from the scheduler).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardRequest {
    /// `I/N`.
    Given(Shard),
    /// `N`: the index is the scheduler's (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`,
    /// or `JOB_COMPLETION_INDEX`).
    Count(usize),
    /// `auto`: index and count from a SLURM job array (`SLURM_ARRAY_TASK_ID` less
    /// `SLURM_ARRAY_TASK_MIN`, and `SLURM_ARRAY_TASK_COUNT`). A Kubernetes indexed Job does
    /// not export its completion count, so it needs `N`.
    Scheduler,
}

/// Why a `--shard` text is not a shard request.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ShardRequestError {
    /// It has a `/` but is not a shard `I/N`.
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// Neither `I/N`, a positive count, nor `auto`.
    #[error(
        "`{0}` is neither I/N (e.g. 0/4), a shard count N (the index from SLURM_ARRAY_TASK_ID \
         or JOB_COMPLETION_INDEX) nor `auto`"
    )]
    Unrecognised(String),
}

impl FromStr for ShardRequest {
    type Err = ShardRequestError;

    /// Parses `I/N`, `N` or `auto`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.trim() == "auto" {
            return Ok(ShardRequest::Scheduler);
        }
        if s.contains('/') {
            return Ok(ShardRequest::Given(s.parse()?));
        }
        match s.trim().parse::<usize>() {
            Ok(n) if n > 0 => Ok(ShardRequest::Count(n)),
            _ => Err(ShardRequestError::Unrecognised(s.into())),
        }
    }
}

/// The SLURM array variables, and Kubernetes' index of an indexed Job.
const SLURM_ID: &str = "SLURM_ARRAY_TASK_ID";
const SLURM_MIN: &str = "SLURM_ARRAY_TASK_MIN";
const SLURM_COUNT: &str = "SLURM_ARRAY_TASK_COUNT";
const K8S_INDEX: &str = "JOB_COMPLETION_INDEX";

/// Why the scheduler's environment gives no shard for a `--shard N` or `--shard auto`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SchedulerError {
    /// A variable that should hold an index or count holds something else.
    #[error("{name}={value} is not a non-negative integer")]
    NotAnInteger {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
    },
    /// One array variable is set without another it needs.
    #[error("{set} is set but {missing} is not")]
    Missing {
        /// The variable that is set.
        set: &'static str,
        /// The variable that is not.
        missing: &'static str,
    },
    /// `SLURM_ARRAY_TASK_ID` below `SLURM_ARRAY_TASK_MIN`.
    #[error("{SLURM_ID}={id} is below {SLURM_MIN}={min}")]
    IdBelowMin {
        /// The task id.
        id: usize,
        /// The array's first id.
        min: usize,
    },
    /// The variables give an index at or beyond the count.
    #[error(
        "{from} gives shard index {index}, not below the count {count} (the array must number \
         its {count} tasks contiguously, e.g. --array=0-{last})",
        last = count - 1
    )]
    IndexNotBelowCount {
        /// Which variables gave the index.
        from: String,
        /// The index.
        index: usize,
        /// The count.
        count: usize,
    },
    /// `--shard auto` inside a Kubernetes indexed Job, which does not export its count.
    #[error(
        "{K8S_INDEX} gives the index but not the count: give --shard N, N the Job's completions"
    )]
    NoCount,
    /// `--shard auto` outside a SLURM job array.
    #[error(
        "--shard auto needs a SLURM job array ({SLURM_ID}, {SLURM_MIN}, {SLURM_COUNT}); none is \
         set: give --shard I/N"
    )]
    NoArray,
    /// `--shard N` inside an array of another size.
    #[error("--shard {given} but the job array has {SLURM_COUNT}={array} tasks")]
    CountDiffers {
        /// `N`.
        given: usize,
        /// The array's task count.
        array: usize,
    },
    /// `--shard N` with no scheduler index set.
    #[error(
        "--shard {0} takes its index from {SLURM_ID} or {K8S_INDEX}; neither is set: give \
         --shard I/{0}"
    )]
    NoIndex(usize),
}

impl ShardRequest {
    /// The shard, reading what is not given from the scheduler's environment through `env`
    /// (`std::env::var` in the CLI), with a note saying which variables it used (`None` for
    /// `I/N`). An array of `N` tasks must be contiguous (`--array=M-(M+N-1)`), so that task
    /// `ID` is shard `ID - M`.
    pub fn resolve(
        self,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<(Shard, Option<String>), SchedulerError> {
        let int = |name: &'static str| -> Result<Option<usize>, SchedulerError> {
            env(name)
                .map(|v| {
                    v.trim()
                        .parse::<usize>()
                        .map_err(|_| SchedulerError::NotAnInteger { name, value: v })
                })
                .transpose()
        };
        let slurm = || -> Result<Option<(usize, String)>, SchedulerError> {
            let Some(id) = int(SLURM_ID)? else {
                return Ok(None);
            };
            let min = int(SLURM_MIN)?.ok_or(SchedulerError::Missing {
                set: SLURM_ID,
                missing: SLURM_MIN,
            })?;
            let index = id
                .checked_sub(min)
                .ok_or(SchedulerError::IdBelowMin { id, min })?;
            Ok(Some((
                index,
                format!("{SLURM_ID}={id} - {SLURM_MIN}={min}"),
            )))
        };
        let shard = |index: usize, count: usize, from: String| {
            if index < count {
                Ok((Shard { index, count }, Some(from)))
            } else {
                Err(SchedulerError::IndexNotBelowCount { from, index, count })
            }
        };
        match self {
            ShardRequest::Given(s) => Ok((s, None)),
            ShardRequest::Scheduler => match slurm()? {
                Some((index, from)) => {
                    let count =
                        int(SLURM_COUNT)?
                            .filter(|&n| n > 0)
                            .ok_or(SchedulerError::Missing {
                                set: SLURM_ID,
                                missing: SLURM_COUNT,
                            })?;
                    shard(index, count, format!("{from}, {SLURM_COUNT}={count}"))
                }
                None if env(K8S_INDEX).is_some() => Err(SchedulerError::NoCount),
                None => Err(SchedulerError::NoArray),
            },
            ShardRequest::Count(count) => {
                if let Some((index, from)) = slurm()? {
                    if let Some(n) = int(SLURM_COUNT)?.filter(|&n| n != count) {
                        return Err(SchedulerError::CountDiffers {
                            given: count,
                            array: n,
                        });
                    }
                    return shard(index, count, from);
                }
                match int(K8S_INDEX)? {
                    Some(index) => shard(index, count, format!("{K8S_INDEX}={index}")),
                    None => Err(SchedulerError::NoIndex(count)),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scheduler_indices() {
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                vars.iter()
                    .find(|(name, _)| *name == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let slurm: &[(&str, &str)] = &[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        let (s, note) = ShardRequest::Scheduler.resolve(env(slurm)).unwrap();
        assert_eq!(s, Shard { index: 2, count: 4 });
        assert!(note
            .unwrap()
            .contains("SLURM_ARRAY_TASK_ID=5 - SLURM_ARRAY_TASK_MIN=3"));
        assert_eq!(ShardRequest::Count(4).resolve(env(slurm)).unwrap().0, s);
        assert_eq!(
            ShardRequest::Count(3).resolve(env(slurm)),
            Err(SchedulerError::CountDiffers { given: 3, array: 4 })
        );
        let k8s: &[(&str, &str)] = &[("JOB_COMPLETION_INDEX", "1")];
        let (s, note) = ShardRequest::Count(3).resolve(env(k8s)).unwrap();
        assert_eq!(s, Shard { index: 1, count: 3 });
        assert_eq!(note.as_deref(), Some("JOB_COMPLETION_INDEX=1"));
        let no_count = ShardRequest::Scheduler.resolve(env(k8s)).unwrap_err();
        assert_eq!(no_count, SchedulerError::NoCount);
        assert!(no_count.to_string().contains("--shard N"));
        assert!(
            matches!(
                ShardRequest::Count(1).resolve(env(k8s)),
                Err(SchedulerError::IndexNotBelowCount {
                    index: 1,
                    count: 1,
                    ..
                })
            ),
            "index 1 of 1"
        );
        assert_eq!(
            ShardRequest::Scheduler.resolve(env(&[])),
            Err(SchedulerError::NoArray)
        );
        assert_eq!(
            ShardRequest::Count(2).resolve(env(&[])),
            Err(SchedulerError::NoIndex(2))
        );
        let below: &[(&str, &str)] = &[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(
            ShardRequest::Scheduler.resolve(env(below)),
            Err(SchedulerError::IdBelowMin { id: 1, min: 3 })
        );
        // A given shard ignores the environment.
        let (s, note) = ShardRequest::Given(Shard { index: 0, count: 2 })
            .resolve(env(slurm))
            .unwrap();
        assert_eq!((s, note), (Shard { index: 0, count: 2 }, None));
        assert_eq!("auto".parse(), Ok(ShardRequest::Scheduler));
        assert_eq!("4".parse(), Ok(ShardRequest::Count(4)));
        assert_eq!(
            "1/4".parse(),
            Ok(ShardRequest::Given(Shard { index: 1, count: 4 }))
        );
        for bad in ["0", "x", "4/4", ""] {
            assert!(bad.parse::<ShardRequest>().is_err(), "{bad}");
        }
    }

    #[test]
    fn parse_and_partition() {
        let s: Shard = "1/3".parse().unwrap();
        assert_eq!(s, Shard { index: 1, count: 3 });
        assert_eq!(s.to_string(), "1/3");
        for bad in ["3/3", "1", "a/2", "1/0", "-1/2", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        // Every run is in exactly one shard.
        for run in 0..50 {
            let n = (0..4)
                .filter(|&i| Shard { index: i, count: 4 }.contains(run))
                .count();
            assert_eq!(n, 1);
        }
    }
}
