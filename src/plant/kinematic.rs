//! The ideal kinematic plant (paper section IV): the steering angles are its
//! state, the allowed direction `T` follows from them by the forward
//! transformation, the human sets the speed along it, and ideal servos turn at the
//! commanded rates.

use super::StepError;
use crate::cobot::{Architecture, Forward, Kinematics};
use nalgebra::SVector;

/// The true cobot on the paper's ideal plant: its configuration and steering,
/// with the forward transformation, the signed allowed direction and the CVTs'
/// disagreement kept at that state. The state changes only through
/// [`KinematicPlant::move_to`], which renews them, so they are never stale.
#[derive(Clone, Debug)]
pub struct KinematicPlant<A, const N: usize, const C: usize> {
    arch: A,
    config: SVector<f64, N>,
    steering: SVector<f64, C>,
    travelled: f64,
    direction: SVector<f64, N>,
    disagreement: f64,
    forward: Forward<N>,
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> KinematicPlant<A, N, C> {
    /// The cobot `arch` at `config` and `steering`, the allowed direction
    /// signed like `direction`.
    pub fn new(
        arch: A,
        config: SVector<f64, N>,
        steering: SVector<f64, C>,
        direction: SVector<f64, N>,
    ) -> Self {
        let forward = arch.forward(&config, &steering);
        let mut p = KinematicPlant {
            arch,
            config,
            steering,
            travelled: 0.0,
            direction,
            disagreement: forward.disagreement,
            forward,
        };
        p.direction = p.signed(forward.direction);
        p
    }

    /// The true cobot.
    pub fn arch(&self) -> &A {
        &self.arch
    }

    /// The configuration, task coordinates.
    pub fn config(&self) -> &SVector<f64, N> {
        &self.config
    }

    /// The steering angles, rad.
    pub fn steering(&self) -> &SVector<f64, C> {
        &self.steering
    }

    /// The pathlength travelled.
    pub fn travelled(&self) -> f64 {
        self.travelled
    }

    /// The allowed direction at the state, its sign continuous along the run.
    pub fn direction(&self) -> &SVector<f64, N> {
        &self.direction
    }

    /// The CVTs' disagreement at the state.
    pub fn disagreement(&self) -> f64 {
        self.disagreement
    }

    /// The forward transformation at the state, as computed (sign not fixed):
    /// whoever evaluates at the current state reads it instead of computing it
    /// again.
    pub fn forward(&self) -> &Forward<N> {
        &self.forward
    }

    /// The allowed direction at `(config, steering)`, signed like the remembered one.
    #[inline]
    pub fn allowed_direction(
        &self,
        config: &SVector<f64, N>,
        steering: &SVector<f64, C>,
    ) -> SVector<f64, N> {
        self.signed(self.arch.forward(config, steering).direction)
    }

    /// A direction signed like the remembered one.
    #[inline]
    pub fn signed(&self, d: SVector<f64, N>) -> SVector<f64, N> {
        crate::math::continuing(&d, &self.direction)
    }

    /// Ends a step at a new state: remembers the forward transformation there,
    /// the new direction and the CVTs' disagreement, and refuses a pose the
    /// true cobot cannot take (the state is the new one either way).
    pub fn move_to(
        &mut self,
        config: SVector<f64, N>,
        steering: SVector<f64, C>,
        travelled: f64,
    ) -> Result<(), StepError> {
        self.config = config;
        self.steering = steering;
        self.travelled = travelled;
        self.forward = self.arch.forward(&self.config, &self.steering);
        self.direction = self.signed(self.forward.direction);
        self.disagreement = self.forward.disagreement;
        self.check()
    }

    /// Refuses a configuration the true cobot cannot take: an arm carried past
    /// full stretch or fold, where its allowed direction is undefined (the
    /// controller, which refuses 1e3 times earlier, reports first when its model
    /// is the cobot).
    pub fn check(&self) -> Result<(), StepError> {
        let k = self.arch.joint_conditioning(&self.config);
        let least = crate::cobot::serial::MIN_JOINT_CONDITIONING * 1e-3;
        if k >= least {
            return Ok(());
        }
        Err(if k == 0.0 {
            StepError::OutOfReach {
                config: self.config.as_slice().to_vec(),
                at_start: false,
            }
        } else {
            StepError::Stretched {
                conditioning: k,
                least,
                at_start: false,
            }
        })
    }
}

/// The ideal plant stepped at the control rate: the person sets the speed along
/// the allowed direction (a speed operator), ideal servos turn at the commanded
/// rates, held over the period, and the pose is integrated by RK4 within it. With
/// it, the sampled loop (sensor noise, delay, faults, the supervisor) runs on the
/// paper's ideal machine too. The human's force is not felt: the person moves the
/// cobot at the profile's speed whatever the force.
#[derive(Clone, Debug)]
pub struct IdealPlant<A, const N: usize, const C: usize> {
    pub plant: KinematicPlant<A, N, C>,
    pub operator: crate::operator::SpeedOperator,
    time: f64,
    /// The speed a user's person holds over the next step, in place of the profile's.
    held_speed: Option<f64>,
    servo_fault: [Option<crate::actuators::ServoFault>; C],
    report: super::PlantReport<N, C>,
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> IdealPlant<A, N, C> {
    pub fn new(plant: KinematicPlant<A, N, C>, operator: crate::operator::SpeedOperator) -> Self {
        let report = super::PlantReport {
            disagreement: plant.disagreement,
            ..Default::default()
        };
        IdealPlant {
            plant,
            operator,
            time: 0.0,
            held_speed: None,
            servo_fault: [None; C],
            report,
        }
    }

    fn velocity(
        &self,
        config: &SVector<f64, N>,
        steering: &SVector<f64, C>,
        t: f64,
    ) -> SVector<f64, N> {
        self.plant.allowed_direction(config, steering) * self.speed(t)
    }

    /// The person's speed at `t`: held by a user's command, else the profile's.
    fn speed(&self, t: f64) -> f64 {
        self.held_speed.unwrap_or_else(|| self.operator.speed(t))
    }
}

impl<A: Architecture<N, C>, const N: usize, const C: usize> super::SampledPlant<N, C>
    for IdealPlant<A, N, C>
{
    fn sensors(&self, time: f64) -> crate::control::Sensors<N, C> {
        let p = &self.plant;
        crate::control::Sensors {
            time,
            config: p.config,
            // At the current state the allowed direction is the one `new` or `move_to` signed.
            velocity: p.direction * self.operator.speed(time),
            steering: p.steering,
            force: SVector::zeros(),
        }
    }

    fn view(&self, time: f64) -> crate::operator::OperatorView<N> {
        let p = &self.plant;
        crate::operator::OperatorView {
            time,
            config: p.config,
            velocity: p.direction * self.operator.speed(time),
            direction: p.direction,
            apparent_mass: 0.0,
            handle: [p.config[0], p.config[1]],
            frame: A::FRAME,
        }
    }

    fn step(
        &mut self,
        _wrench: &SVector<f64, N>,
        rates: &SVector<f64, C>,
        dt: f64,
    ) -> Result<(), StepError> {
        let mut rates = *rates;
        for (i, f) in self.servo_fault.iter().enumerate() {
            match f {
                Some(crate::actuators::ServoFault::Stuck) => rates[i] = 0.0,
                Some(crate::actuators::ServoFault::Slow(k)) => rates[i] *= k,
                None => {}
            }
        }
        // RK4 of the pose under steering that turns at constant rates over the period.
        let (r0, phi0, t0) = (self.plant.config, self.plant.steering, self.time);
        let f = |tau: f64, r: &SVector<f64, N>| {
            let v = self.velocity(r, &(phi0 + rates * tau), t0 + tau);
            (v, v.norm())
        };
        let v1 = self.plant.direction * self.speed(t0);
        let (k1, s1) = (v1, v1.norm());
        let (k2, s2) = f(dt / 2.0, &(r0 + k1 * (dt / 2.0)));
        let (k3, s3) = f(dt / 2.0, &(r0 + k2 * (dt / 2.0)));
        let (k4, s4) = f(dt, &(r0 + k3 * dt));
        self.plant.move_to(
            r0 + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0),
            phi0 + rates * dt,
            self.plant.travelled + (s1 + 2.0 * (s2 + s3) + s4) * dt / 6.0,
        )?;
        self.time = t0 + dt;
        self.report.disagreement = self.plant.disagreement;
        self.report.steering_rate = rates;
        Ok(())
    }

    fn report(&self) -> &super::PlantReport<N, C> {
        &self.report
    }

    fn set_servo_fault(&mut self, i: usize, fault: Option<crate::actuators::ServoFault>) {
        if let Some(f) = self.servo_fault.get_mut(i) {
            *f = fault;
        }
    }

    fn set_speed(&mut self, speed: Option<f64>) -> bool {
        self.held_speed = speed;
        true
    }

    /// The ideal plant has no inertia: the person moves it at the profile's speed.
    fn task_inertia(&self) -> nalgebra::SMatrix<f64, N, N> {
        nalgebra::SMatrix::zeros()
    }
}
