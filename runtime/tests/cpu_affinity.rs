//! `rt.cpu` is a CPU id inside the process's mask, and helper threads go back to that mask,
//! never wider. Its own test binary: the set-up records the process's mask once per process.

use auvms_runtime::rt_setup::{
    apply_to_current_thread, demote_current_thread, RtConfig, RtSetupError,
};

fn allowed_cpus() -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; sched_getaffinity fills at most its size.
    let set = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        assert_eq!(
            libc::sched_getaffinity(0, size_of::<libc::cpu_set_t>(), &mut set),
            0
        );
        set
    };
    (0..libc::CPU_SETSIZE as usize)
        // SAFETY: reads one bit of a valid set below CPU_SETSIZE.
        .filter(|&cpu| unsafe { libc::CPU_ISSET(cpu, &set) })
        .collect()
}

fn restrict_to(cpu: usize) {
    // SAFETY: a valid set with one bit set, for the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        assert_eq!(
            libc::sched_setaffinity(0, size_of::<libc::cpu_set_t>(), &set),
            0
        );
    }
}

fn pin_only(cpu: usize) -> RtConfig {
    RtConfig {
        fifo_priority: 0,
        cpu: Some(cpu),
        lock_memory: false,
        hold_cpu_dma_latency: false,
        ..RtConfig::default()
    }
}

#[test]
fn the_cpu_setting_is_a_cpu_id_inside_the_process_mask_and_helpers_keep_that_mask() {
    // The highest CPU this process may use stands for systemd's `CPUAffinity=1` on a 2-core
    // machine: the process's mask holds one CPU whose id is not 0.
    let cpu = *allowed_cpus().last().unwrap();
    std::thread::spawn(move || {
        restrict_to(cpu);
        let guard = apply_to_current_thread(&pin_only(cpu), true)
            .unwrap_or_else(|e| panic!("pinning to CPU {cpu} inside the mask {{{cpu}}}: {e}"));
        assert_eq!(guard.cpu, Some(cpu));

        let outside = cpu + 1;
        match apply_to_current_thread(&pin_only(outside), true) {
            Err(RtSetupError::CpuNotAllowed {
                cpu: refused,
                allowed,
            }) => {
                assert_eq!(refused, outside);
                assert_eq!(allowed, cpu.to_string());
            }
            other => panic!("CPU {outside} outside the mask was not refused: {other:?}"),
        }

        let helper_cpus = std::thread::spawn(|| {
            demote_current_thread();
            allowed_cpus()
        })
        .join()
        .unwrap();
        assert_eq!(
            helper_cpus,
            vec![cpu],
            "a demoted helper left the process's mask"
        );
    })
    .join()
    .unwrap();
}
