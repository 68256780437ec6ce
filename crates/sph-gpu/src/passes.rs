//! The compute passes of one step, each a WGSL file under `shaders/step/`
//! prefixed with `common.wgsl`, specialised by the run's pipeline constants
//! when its pipeline is built, and bound to the buffers its source declares.

use crate::GpuError;

/// The source of a pass: `common.wgsl` followed by the pass's own file.
macro_rules! pass_source {
    ($name:literal) => {
        concat!(
            include_str!("../../../shaders/step/common.wgsl"),
            "\n",
            include_str!(concat!("../../../shaders/step/", $name, ".wgsl"))
        )
    };
}

/// The source of a pass that visits neighbour cells: `common.wgsl`,
/// `neighbours.wgsl`, then the pass's own file.
macro_rules! neighbour_pass_source {
    ($name:literal) => {
        concat!(
            include_str!("../../../shaders/step/common.wgsl"),
            "\n",
            include_str!("../../../shaders/step/neighbours.wgsl"),
            "\n",
            include_str!(concat!("../../../shaders/step/", $name, ".wgsl"))
        )
    };
}

/// The source of a pass that combines its workgroup's values: `common.wgsl`,
/// `workgroup.wgsl`, then the pass's own file (and `neighbours.wgsl` for
/// the integration, which needs both).
macro_rules! workgroup_pass_source {
    ($name:literal) => {
        concat!(
            include_str!("../../../shaders/step/common.wgsl"),
            "\n",
            include_str!("../../../shaders/step/workgroup.wgsl"),
            "\n",
            include_str!(concat!("../../../shaders/step/", $name, ".wgsl"))
        )
    };
    ($name:literal, neighbours) => {
        concat!(
            include_str!("../../../shaders/step/common.wgsl"),
            "\n",
            include_str!("../../../shaders/step/workgroup.wgsl"),
            "\n",
            include_str!("../../../shaders/step/neighbours.wgsl"),
            "\n",
            include_str!(concat!("../../../shaders/step/", $name, ".wgsl"))
        )
    };
}

/// Every pass, in the order a step runs them: `(name, WGSL source)`.
pub(crate) const SOURCES: [(&str, &str); 13] = [
    ("grid_count", pass_source!("grid_count")),
    ("scan_blocks", workgroup_pass_source!("scan_blocks")),
    ("scan_totals", workgroup_pass_source!("scan_totals")),
    ("scan_add", pass_source!("scan_add")),
    ("scatter", pass_source!("scatter")),
    ("cell_sort", pass_source!("cell_sort")),
    ("reorder", pass_source!("reorder")),
    ("density", neighbour_pass_source!("density")),
    ("wall_pressure", neighbour_pass_source!("wall_pressure")),
    ("forces", neighbour_pass_source!("forces")),
    ("reduce_step", workgroup_pass_source!("reduce_step")),
    ("step_size", workgroup_pass_source!("step_size")),
    ("integrate", workgroup_pass_source!("integrate", neighbours)),
];

/// The report pass (after integration).
pub(crate) const FINISH: (&str, &str) = ("finish_step", workgroup_pass_source!("finish_step"));

/// Velocity Verlet's second kick (after the forces at the new positions).
pub(crate) const KICK: (&str, &str) = ("kick", workgroup_pass_source!("kick"));

/// The `@binding(N)` numbers a pass declares in group 0 (its own file's
/// declarations: the included files declare none).
pub(crate) fn bindings(source: &str) -> Vec<u32> {
    let mut found: Vec<u32> = source
        .match_indices("@binding(")
        .filter_map(|(k, m)| {
            let rest = &source[k + m.len()..];
            rest[..rest.find(')')?].trim().parse().ok()
        })
        .collect();
    found.sort_unstable();
    found.dedup();
    found
}

/// One pass: its pipeline, its bind group, and how many workgroups it runs.
#[derive(Debug)]
pub(crate) struct Pass {
    pub name: &'static str,
    pub pipeline: wgpu::ComputePipeline,
    pub bind_group: wgpu::BindGroup,
    pub groups: u32,
}

/// Builds the pass `name` from `source` with the run's `constants`, binding
/// `buffers[N]` to each binding `N` it declares.
pub(crate) fn build(
    device: &wgpu::Device,
    name: &'static str,
    source: &str,
    constants: &[(&str, f64)],
    buffers: &[&wgpu::Buffer],
    groups: u32,
) -> Result<Pass, GpuError> {
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(name),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            zero_initialize_workgroup_memory: false,
        },
        cache: None,
    });
    let layout = pipeline.get_bind_group_layout(0);
    let entries: Vec<wgpu::BindGroupEntry<'_>> = bindings(source)
        .into_iter()
        .map(|binding| wgpu::BindGroupEntry {
            binding,
            resource: buffers[binding as usize].as_entire_binding(),
        })
        .collect();
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(name),
        layout: &layout,
        entries: &entries,
    });
    if let Some(error) = pollster::block_on(scope.pop()) {
        return Err(GpuError::Pipeline {
            pass: name,
            reason: error.to_string(),
        });
    }
    Ok(Pass {
        name,
        pipeline,
        bind_group,
        groups,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pass parses and validates (naga), with the constants of every
    /// setting at their defaults, and binds only what it declares.
    #[test]
    fn every_pass_is_valid_wgsl() {
        for (name, source) in SOURCES.iter().chain([&FINISH, &KICK]) {
            let module = naga::front::wgsl::parse_str(source)
                .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::all(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"));
            assert!(!bindings(source).is_empty(), "{name} binds nothing");
            assert_eq!(bindings(source)[0], 0, "{name}: the parameters come first");
        }
    }
}
